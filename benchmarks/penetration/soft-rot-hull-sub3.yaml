# README "Penetration": tasks/peg-soft-rot.yaml, the hull peg and 3 Bullet sub-steps per tick
extends: ../../tasks/peg-soft-rot.yaml
name: soft-rot-hull-sub3
geometry:
  peg_collision: hull
physics:
  substeps: 3
