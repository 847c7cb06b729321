# benchmarks/peg/actors4-pipeline.yaml with a longer horizon: γ = 0.995 instead of 0.99 (a success 150
# agent steps away, the far corner of the ±3 mm grid, is discounted by 0.47 instead of 0.22). Does the
# greedy policy's plateau depend less on the seed? Measured in docs/results.md (three seeds each);
# it did, and since session 10 this is tasks/peg.yaml (tested: identical but for the name).
extends: actors4-pipeline.yaml
name: peg-pipeline-gamma0995
dqn:
  gamma: 0.995                      # assumption: the variant's one change
