# README "Gear insertion", the force peaks: tasks/gear.yaml with K5 from 0.7 mm down and damping ratio 2.5 (capture 0.3 mm as the task).
extends: ../../tasks/gear.yaml
name: gear-alignment0.7-damping2.5
oracle:
  alignment_depth_mm: 0.7
admittance:
  damping_ratio: 2.5
