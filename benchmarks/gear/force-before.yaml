# README "Gear insertion", the force peaks: tasks/gear.yaml with the oracle and damping it had before (capture 0.4 mm, K5 from 0.7 mm down, damping ratio 2.5).
extends: ../../tasks/gear.yaml
name: gear-before
oracle:
  capture_radius_mm: 0.4
  alignment_depth_mm: 0.7
admittance:
  damping_ratio: 2.5
