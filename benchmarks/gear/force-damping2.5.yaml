# README "Gear insertion", the force peaks: tasks/gear.yaml with damping ratio 2.5.
extends: ../../tasks/gear.yaml
name: gear-damping2.5
admittance:
  damping_ratio: 2.5
