# benchmarks/peg/average.yaml (tasks/peg.yaml, the default learner, with every evaluated network kept)
# with the observation's force and torque scaled to the contact this cell makes on the block's top
# face instead of the paper's f^m = (20, 20, 40) N, tau^m = 1 Nm: while the oracle searches the ±3 mm
# grid it reads |f_x|, |f_y| 0.1-0.6 N, f_z 1.5-8 N and |tau| 1-25 mNm, 0.005-0.2 of a state number at
# the paper's scales against p_x, p_y of order 1 (docs/peg-evaluation.md, "What the contact tells on
# the top face"). benchmarks/peg/state-scaled.yaml measured these scales with session 8's learner (3 s
# episodes, online network, gamma 0.99); this file measures them with today's. Measured in
# docs/peg-evaluation.md ("Session 18").
extends: average.yaml
name: peg-state-scaled-average
state:
  force_scale_N: [2.0, 2.0, 10.0]   # assumption: about the largest search-phase reading
  torque_scale_Nm: [0.05, 0.05]     # assumption: likewise
  bound: 50.0                       # assumption: the clip, past every termination limit at these scales (the 2 Nm torque limit is 40)
