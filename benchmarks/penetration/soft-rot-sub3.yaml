# README "Penetration": tasks/peg-soft-rot.yaml (the 2° configuration) with 3 Bullet sub-steps per tick
extends: ../../tasks/peg-soft-rot.yaml
name: soft-rot-sub3
physics:
  substeps: 3
