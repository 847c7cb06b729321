# The nine-action set of tasks/peg-omni.yaml (K1 turned to every diagonal, K2 / K3 mirrored, K4)
# learnt from the paper's start and hole errors, everything else the default's (session 22): the
# default's grid misses end with the tip past the hole along an axis none of K1-K4 moves back along
# (docs/peg-evaluation.md, "Session 21"). Does an action set that can move back insert the border?
# Measured in docs/peg-evaluation.md ("Session 22").
extends: omni-default.yaml
name: peg-omni-paper-start
description: Peg-in-hole, 20 µm clearance, start at (-3, +3) mm from the believed hole, hole error up to ±3.5 mm, tilt 0-2° (30 % upright), 6 s episodes, nine actions.
initial:
  offset:
    kind: fixed
    center_mm: [-3.0, 3.0]          # paper: tasks/peg.yaml's start
    half_width_mm: [0.0, 0.0]
  hole_error:
    distribution: square            # assumption: tasks/peg.yaml's uniform ±3.5 mm square
    half_width_mm: 3.5
