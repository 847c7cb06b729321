# README "Penetration": tasks/peg.yaml, the hull peg and 3 Bullet sub-steps per 1 ms tick
extends: ../../tasks/peg.yaml
name: peg-hull-sub3
geometry:
  peg_collision: hull
physics:
  substeps: 3
