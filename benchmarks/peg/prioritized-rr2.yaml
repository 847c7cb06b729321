# benchmarks/peg/prioritized.yaml with two gradient steps each time one is due (as
# benchmarks/peg/replay-ratio2.yaml): prioritised replay at a replay ratio of 2. Measured in
# docs/peg-evaluation.md ("Session 17").
extends: prioritized.yaml
name: peg-prioritized-rr2
dqn:
  gradient_steps: 2                 # assumption: not the paper's; as replay-ratio2.yaml
  prioritized:
    alpha: 0.6                      # assumption: as prioritized.yaml
    beta_start: 0.4                 # assumption: as prioritized.yaml
    beta_steps: 130000              # assumption: twice prioritized.yaml's, for twice the gradient steps
    epsilon: 1.0e-6                 # assumption: as prioritized.yaml
