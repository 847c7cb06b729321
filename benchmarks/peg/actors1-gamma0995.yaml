# tasks/peg.yaml with the classic DQN loop (one episode at a time, the learner acting at every step):
# the episodes-to-converge reference for issue 16's "parallel rounds must not cost more than 20 % more
# episodes than dqn.actors: 1" on today's default (γ 0.995; benchmarks/peg/actors1.yaml keeps γ 0.99,
# session 9's default). Measured in docs/results.md ("Training on both cores", session 14).
extends: _before-session20.yaml
name: peg-actors1-gamma0995
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop
  pipeline: false
