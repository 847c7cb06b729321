# tasks/peg.yaml with longer held random actions (session 22): an exploring step holds its random
# stiffness for n ~ zeta(1.5) agent steps instead of zeta(2): 39 % of the holds one step (61 % with
# 2) and 24 % ten or more (6 %). The grid's misses are cycles of the greedy policy far out on the
# border; longer holds carry exploration farther from where the policy goes. Measured in
# docs/peg-evaluation.md ("Session 22").
extends: ../../tasks/peg.yaml
name: peg-mu15-default
dqn:
  temporal_exploration:
    mu: 1.5                         # assumption: not the paper's; the variant's one change
