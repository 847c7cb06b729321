# benchmarks/peg/average.yaml (tasks/peg.yaml with every evaluated network kept) with two gradient
# steps each time one is due (dqn.gradient_steps 2: a replay ratio of 2 minibatches per env step
# instead of 1). The target network then syncs and the average moves twice as often per env step
# (both count gradient steps). Measured in docs/peg-evaluation.md ("Session 17").
extends: average.yaml
name: peg-replay-ratio2
dqn:
  gradient_steps: 2                 # assumption: not the paper's; the learner's work per episode doubles
