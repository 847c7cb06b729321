# benchmarks/peg/actors4-pipeline.yaml exploring longer: ε decays by 0.99 an episode instead of 0.985
# (ε 0.08 after 250 episodes and at its 0.02 floor after ≈ 390, against 0.02 after ≈ 260). Does the
# greedy policy's plateau depend less on the seed? Measured in docs/results.md (three seeds each).
extends: actors4-pipeline.yaml
name: peg-pipeline-eps099
dqn:
  epsilon_decay: 0.99               # assumption: the variant's one change
