# README "Penetration": tasks/peg-soft-rot.yaml (the 2° configuration) with 10 Bullet sub-steps per tick
extends: ../../tasks/peg-soft-rot.yaml
name: soft-rot-sub10
physics:
  substeps: 10
