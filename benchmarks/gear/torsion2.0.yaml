# README "Gear insertion", what the measurements chose: tasks/gear.yaml with one change.
extends: ../../tasks/gear.yaml
name: gear-torsion2.0
grasp:
  torsion_stiffness_Nm_per_rad: 2.0
