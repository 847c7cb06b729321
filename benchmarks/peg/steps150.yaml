# tasks/peg.yaml with the 3 s episode (150 agent steps) it had from issue 15 until session 9: the three
# learned policies of docs/peg-evaluation.md's "3 s episodes" sections were trained and measured on it.
extends: ../../tasks/peg.yaml
name: peg
termination:
  max_steps: 150                    # assumption: 3 s (the default before session 9)
