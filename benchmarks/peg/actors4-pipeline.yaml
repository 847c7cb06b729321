# benchmarks/peg/actors4.yaml with the pipeline (issue 16, part 3): round r+1 is collected with the
# weights from before round r was learnt, while the learner learns round r (docs/actors.md).
extends: actors4.yaml
name: peg-actors4-pipeline
dqn:
  pipeline: true                    # assumption: one round stale, so the learner's time overlaps the actors'
