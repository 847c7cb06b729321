# benchmarks/peg/replay-ratio2.yaml with four gradient steps each time one is due (a replay ratio of
# 4). Measured in docs/peg-evaluation.md ("Session 17").
extends: average.yaml
name: peg-replay-ratio4
dqn:
  gradient_steps: 4                 # assumption: not the paper's; the learner's work per episode ×4
