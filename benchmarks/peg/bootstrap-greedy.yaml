# benchmarks/peg/bootstrap-shared.yaml (five heads, every transition in every head's loss) with no
# ε-dithering: each training episode is acted greedily by its head, as in Osband et al. (2016), whose
# bootstrapped DQN explores by the heads' disagreement alone. With ε-greedy on top (the default's
# schedule, 1 → 0.02), a head's 105-step commitment to one stiffness is broken by random steps.
# Measured in docs/peg-evaluation.md ("Session 19").
extends: bootstrap-shared.yaml
name: peg-bootstrap-greedy
dqn:
  epsilon_start: 0.0                # assumption: Osband et al.'s ε = 0, the heads' disagreement is the only exploration
  epsilon_min: 0.0
