# tasks/peg.yaml learnt in rounds of 4 actor episodes (issue 16, part 3): `stiffrl train
# benchmarks/peg/actors4.yaml --workers 2` spreads each round over two processes; the run is the same
# for any --workers. What it costs in episodes to converge against actors: 1: docs/actors.md.
extends: _before-session20.yaml
name: peg-actors4
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 4                         # assumption: 4 episodes a round (2 per worker on 2 cores), each acting with the weights learnt from the rounds before
  pipeline: false                   # assumption: the learner learns a round after it is collected (no stale weights)
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
