# The spiral search where the paper's robot is: the hole a few millimetres from where the search
# starts (here 4.2 mm, the (−3, +3) mm start of peg.yaml), with no better estimate to move to first.
# `--policy spiral` only; the time limit is raised so the episode measures how long the spiral takes.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-spiral-start
description: Spiral search about the start position, hole 4.2 mm away, 40 s limit.
spiral:
  center: start                     # assumption: spiral where the episode starts, not about the nominal hole
termination:
  max_steps: 2000                   # assumption: 40 s, to measure the time rather than cut it at 4 s
