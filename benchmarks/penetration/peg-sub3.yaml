# README "Penetration": tasks/peg.yaml with 3 Bullet sub-steps per 1 ms tick
extends: ../../tasks/peg.yaml
name: peg-sub3
physics:
  substeps: 3
