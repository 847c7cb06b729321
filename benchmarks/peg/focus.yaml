# tasks/peg.yaml with half the training episodes drawn where recent training episodes failed
# (dqn.focus) and the Polyak-averaged greedy policy of benchmarks/peg/average.yaml: the square of
# hole errors (±3.5 mm) cut into 7 × 7 cells of 1 mm, a cell drawn in proportion to its failure rate
# over its last 10 training episodes. Held-out evaluations keep the task's uniform draws.
# Measured in docs/peg-evaluation.md ("Training where it fails", session 15).
extends: ../../tasks/peg.yaml
name: peg-focus
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  focus:
    fraction: 0.5                   # assumption: half the episodes focused, half from the task's distribution
    bins: 7                         # assumption: 1 mm cells over the ±3.5 mm square
    window: 10                      # assumption: a cell's last 10 training episodes
  average_tau: 0.001                # as benchmarks/peg/average.yaml
  keep_snapshots: true
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
