# tasks/peg.yaml with a replay buffer that keeps the whole run: 100 000 transitions instead of 50 000
# (500 episodes of at most 200 agent steps fit). Issue 15: the rare states the greedy search gets
# wrong (overshot past the hole's axis, pressed beside it) are mostly visited by the early, ε-greedy
# episodes, which a 50 000 buffer forgets after ≈ 400 episodes; does keeping them help?
extends: ../../tasks/peg.yaml
name: peg-buffer100k
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  buffer_size: 100000               # assumption: the variant's one change
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
