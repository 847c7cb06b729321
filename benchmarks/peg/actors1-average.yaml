# benchmarks/peg/average.yaml (the default with the Polyak-averaged greedy policy) with the classic
# DQN loop (one episode at a time, the learner acting at every step): the episodes-to-converge
# reference of the averaged pipeline for issue 16's "parallel rounds must not cost more than 20 %
# more episodes than dqn.actors: 1". Measured in docs/results.md (session 15).
extends: average.yaml
name: peg-actors1-average
dqn:
  actors: 1                         # assumption: the classic loop
  pipeline: false
