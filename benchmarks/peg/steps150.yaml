# tasks/peg.yaml with the 3 s episode (150 agent steps) it had from issue 15 until session 9, and the
# classic DQN loop (the default until session 10): the three
# learned policies of docs/peg-evaluation.md's "3 s episodes" sections were trained and measured on it.
extends: _before-session20.yaml
name: peg
termination:
  max_steps: 150                    # assumption: 3 s (the default before session 9)
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop, the default's learner until session 10
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
