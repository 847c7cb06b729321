# README "Gear insertion", the force peaks: tasks/gear.yaml with capture 0.4 mm and damping ratio 2.5 (K5 from 0.1 mm down as the task).
extends: ../../tasks/gear.yaml
name: gear-capture0.4-damping2.5
oracle:
  capture_radius_mm: 0.4
admittance:
  damping_ratio: 2.5
