# peg-zones-mouth10.yaml with the chamfer-end zone at 30 sub-steps while the circle where the chamfer
# ends is within 0.1 mm of the top face: session 14's new seed 1 left 9.90 µm at 0° (episode 68) with
# the part tilted 3.95° 0.51 mm down the mouth, that circle straddling the top face, at the mouth's 10
# sub-steps; 30 there read 2.46 µm (issue 16, session 14; docs/physics.md). tasks/peg-faithful.yaml is
# this file but for its name (tested).
extends: peg-zones-mouth10.yaml
name: peg-zones-mouth10-ce30
physics:
  substep_zones:
    chamfer_end: {substeps: 30, above_mm: 0.1, below_mm: 0.1}   # assumption under test
