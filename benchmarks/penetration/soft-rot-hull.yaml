# README "Penetration": tasks/peg-soft-rot.yaml with the hull peg
extends: ../../tasks/peg-soft-rot.yaml
name: soft-rot-hull
geometry:
  peg_collision: hull
