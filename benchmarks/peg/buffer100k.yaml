# tasks/peg.yaml with a replay buffer that keeps the whole run: 100 000 transitions instead of 50 000
# (500 episodes of at most 200 agent steps fit). Issue 15: the rare states the greedy search gets
# wrong (overshot past the hole's axis, pressed beside it) are mostly visited by the early, ε-greedy
# episodes, which a 50 000 buffer forgets after ≈ 400 episodes; does keeping them help?
extends: _before-session20.yaml
name: peg-buffer100k
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  buffer_size: 100000               # assumption: the variant's one change
