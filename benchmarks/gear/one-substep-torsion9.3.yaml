# README "Gear insertion", penetration table, row 2: tasks/gear.yaml with 1 Bullet sub-step and the
# prototype's grasp torsion (the configuration before the task settled on 3 sub-steps and 0.45 Nm/rad).
extends: ../../tasks/gear.yaml
name: gear-one-substep
physics:
  substeps: 1
grasp:
  torsion_stiffness_Nm_per_rad: 9.3
