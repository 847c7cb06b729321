# benchmarks/peg/bootstrap.yaml with every transition in every head's loss (mask_probability 1): the
# heads differ only by their initial weights and by the episodes each acts, as in Osband et al.'s
# p = 1 runs. With p = 0.5 each head learnt from half the data and seed 1's greedy evaluations stayed
# at 10-25 % for 225 episodes (the default's: 25-60 %). Measured in docs/peg-evaluation.md ("Session 18").
extends: bootstrap.yaml
name: peg-bootstrap-shared
dqn:
  bootstrap:
    heads: 5
    mask_probability: 1.0           # assumption: every head learns from every transition
