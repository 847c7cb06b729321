# CI smoke run of `stiffrl train`: tasks/peg.yaml with a tiny network and a short, easy episode, so a
# real training run (simulator, DQN, checkpoints, log, evaluation) ends to end in well under 3 minutes.
# Not a task to report results on.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-smoke
description: Smoke test of the training pipeline (tiny network, few episodes).
initial:
  offset:
    kind: fixed
    center_mm: [-0.3, 0.3]          # assumption: start nearly over the hole so episodes are short
  hole_error: {distribution: square, half_width_mm: 0.0}   # assumption: no hole error
trajectory:
  start_height_mm: 0.3              # assumption: short approach
termination:
  max_steps: 60                     # assumption: 1.2 s
dqn:
  hidden: [16]
  buffer_size: 2000
  batch_size: 16
  target_sync_steps: 50
  learning_starts: 20
  eval_every_episodes: 2
  eval_episodes: 2                  # two, so that `train --workers 2` spreads an evaluation
