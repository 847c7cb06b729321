# README "Gear insertion", what the measurements chose: tasks/gear.yaml with one change.
extends: ../../tasks/gear.yaml
name: gear-torsion9.3
grasp:
  torsion_stiffness_Nm_per_rad: 9.3
