# tasks/peg.yaml with half the training episodes drawn where recent training episodes failed
# (dqn.focus) and the Polyak-averaged greedy policy of benchmarks/peg/average.yaml: the square of
# hole errors (±3.5 mm) cut into 7 × 7 cells of 1 mm, a cell drawn in proportion to its failure rate
# over its last 10 training episodes. Held-out evaluations keep the task's uniform draws.
# Measured in docs/peg-evaluation.md ("Training where it fails", session 15).
extends: _before-session20.yaml
name: peg-focus
dqn:
  focus:
    fraction: 0.5                   # assumption: half the episodes focused, half from the task's distribution
    bins: 7                         # assumption: 1 mm cells over the ±3.5 mm square
    window: 10                      # assumption: a cell's last 10 training episodes
  average_tau: 0.001                # as benchmarks/peg/average.yaml
  keep_snapshots: true
