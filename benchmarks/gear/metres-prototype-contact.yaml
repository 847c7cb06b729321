# README "Gear insertion", penetration table, row 3: the feasibility prototype's contact settings —
# a metre world with zero collision margins and a 0.1 mm contact breaking threshold, 1 sub-step,
# its grasp torsion 9.3 Nm/rad.
extends: ../../tasks/gear.yaml
name: gear-metres-prototype-contact
physics:
  length_unit: m
  collision_margin_m: 0.0
  contact_breaking_threshold: 1.0e-4
  substeps: 1
grasp:
  torsion_stiffness_Nm_per_rad: 9.3
