# tasks/peg.yaml with the classic DQN loop (one episode at a time, the learner acting at every step):
# the default of session 9, on which docs/peg-evaluation.md's "actors: 1" seeds 1-3 (4 s episodes)
# were trained (as peg-steps200, identical but for the name). Session 10 made pipelined rounds of 4
# the default (docs/results.md, "Training on both cores").
extends: _before-session20.yaml
name: peg-actors1
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
