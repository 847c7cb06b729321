# README "Gear insertion", the force peaks: tasks/gear.yaml with K5 from 0.7 mm down.
extends: ../../tasks/gear.yaml
name: gear-alignment0.7
oracle:
  alignment_depth_mm: 0.7
