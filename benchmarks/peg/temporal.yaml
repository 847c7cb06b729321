# tasks/peg.yaml (as benchmarks/peg/average.yaml: every evaluated network kept) with temporally-extended
# ε-greedy exploration (εz-greedy, Dabney, Ostrovski & Barreto 2021): an exploring actor holds its
# random stiffness for n ~ zeta(2) agent steps instead of one. The far corner of the hole-error grid
# needs K1 held for ≈ 100 steps (the oracle at e = (3, −3)); one-step ε-greedy almost never does that.
# Measured in docs/peg-evaluation.md ("Session 19").
extends: average.yaml
name: peg-temporal
dqn:
  temporal_exploration:
    mu: 2.0                         # assumption: Dabney et al.'s default exponent; P(n ≥ 100) ≈ 0.6 % a draw; 19 % of the 200-step episodes at ε = 1 hold one action for 100 steps or more (simulated)
    max_steps: 10000                # assumption: their cap; an episode here is 200 agent steps, so in effect uncapped
