# benchmarks/peg/average.yaml (tasks/peg.yaml with every evaluated network kept) with prioritised
# replay of transitions (dqn.prioritized; Schaul et al. 2016, proportional): a transition is drawn
# in proportion to its last |TD error|^alpha, its loss weighted by (N P)^-beta. The hole error's
# rare cells (the far corner's few successes) carry large TD errors, so they are replayed more than
# their share. Measured in docs/peg-evaluation.md ("Session 17").
extends: average.yaml
name: peg-prioritized
dqn:
  prioritized:
    alpha: 0.6                      # assumption: Schaul et al.'s proportional variant
    beta_start: 0.4                 # assumption: Schaul et al.
    beta_steps: 65000               # assumption: β reaches 1 near the 500-episode bar (session 15: 65 370 env steps, one gradient step each)
    epsilon: 1.0e-6                 # assumption: every transition keeps a chance to be drawn
