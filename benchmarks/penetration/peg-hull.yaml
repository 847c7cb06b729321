# README "Penetration": tasks/peg.yaml with the peg as one convex hull (no internal caps at the chamfer's end)
extends: ../../tasks/peg.yaml
name: peg-hull
geometry:
  peg_collision: hull
