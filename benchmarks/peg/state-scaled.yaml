# tasks/peg.yaml with the observation's force and torque scaled to the contact this cell makes instead of
# the paper's f^m = (20, 20, 40) N, tau^m = 1 Nm (docs/peg-evaluation.md "State scales"). While the oracle
# searches the ±3 mm grid it reads |f_x|, |f_y| 0.1-0.6 N, f_z 1.5-8 N and |tau| 1-25 mNm: 0.005-0.2 of the
# state at the paper's scales. Measured with seeds 1 and 2 (500 episodes each): no better on the grid
# (seed 1 79.6 / 83.7 %, seed 2 36.7 / 85.7 % at 0° / 2°, against 81.6 / 85.7 % and 42.9 / 83.7 %), so
# the default keeps the paper's scales.
extends: _before-session20.yaml
name: peg-state-scaled
state:
  force_scale_N: [2.0, 2.0, 10.0]   # assumption: about the largest search-phase reading
  torque_scale_Nm: [0.05, 0.05]     # assumption: likewise
  bound: 50.0                       # assumption: the clip, past every termination limit at these scales (the 2 Nm torque limit is 40)

termination:
  max_steps: 150                    # 3 s, tasks/peg.yaml's until session 9, where this study was measured
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # the classic loop, the default's learner until session 10, where this study was measured
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
