# benchmarks/peg/bootstrap-shared.yaml (five heads, every transition in every head's loss, one head
# acting each training episode) with benchmarks/peg/temporal.yaml's exploration (an exploring step
# holds its random stiffness for n ~ zeta(2) agent steps): deep exploration by a consistent head and
# by held random actions together. Measured in docs/peg-evaluation.md ("Session 19").
extends: bootstrap-shared.yaml
name: peg-temporal-bootstrap
dqn:
  temporal_exploration:
    mu: 2.0                         # assumption: as benchmarks/peg/temporal.yaml
    max_steps: 10000                # assumption: as benchmarks/peg/temporal.yaml
