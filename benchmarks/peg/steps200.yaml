# tasks/peg.yaml with a 4 s episode (200 agent steps, the pre-issue-15 default's) instead of 3 s: do the
# learned policies' timeouts on the grid's edge cells need only more time? (docs/peg-evaluation.md)
extends: ../../tasks/peg.yaml
name: peg-steps200
termination:
  max_steps: 200                    # assumption: 4 s
