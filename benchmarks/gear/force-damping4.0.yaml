# README "Gear insertion", the force peaks: tasks/gear.yaml with damping ratio 4.0.
extends: ../../tasks/gear.yaml
name: gear-damping4.0
admittance:
  damping_ratio: 4.0
