# README "Gear insertion", what the measurements chose: tasks/gear.yaml with the prototype's grasp torsion and one more change.
extends: ../../tasks/gear.yaml
name: gear-torsion9.3-travel15
grasp:
  torsion_stiffness_Nm_per_rad: 9.3
trajectory:
  travel_below_surface_mm: 15.0
