# tasks/peg-omni.yaml (nine actions, the start over the believed hole, the hole error uniform in a
# 3 mm disc) learnt as tasks/peg.yaml learns since session 20: pipelined rounds of 4 actor episodes,
# γ = 0.995, the Polyak-averaged greedy network, five bootstrapped heads with held random actions,
# 30 % of the episodes upright and 6 s episodes. omni-pipeline.yaml is the same with session 11's
# learner (one network, ε-greedy, the range alone, 4 s), where seed 1 alone met ≥ 95 % in every
# direction. Measured in docs/peg-evaluation.md ("Session 21").
extends: ../../tasks/peg-omni.yaml
name: peg-omni-default
dqn:
  actors: 4                         # assumption: tasks/peg.yaml's learner, every line below
  pipeline: true
  gamma: 0.995
  average_tau: 0.001
  bootstrap: {heads: 5, mask_probability: 1.0}
  temporal_exploration: {mu: 2.0, max_steps: 10000}
  keep_snapshots: true
initial:
  tilt_upright_probability: 0.3     # assumption: tasks/peg.yaml's upright share
termination:
  max_steps: 300                    # assumption: tasks/peg.yaml's 6 s
