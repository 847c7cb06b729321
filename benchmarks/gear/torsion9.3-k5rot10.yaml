# README "Gear insertion", what the measurements chose: tasks/gear.yaml with the prototype's grasp torsion and one more change.
extends: ../../tasks/gear.yaml
name: gear-torsion9.3-k5rot10
grasp:
  torsion_stiffness_Nm_per_rad: 9.3
stiffness:
  matrices:
    K5:
      translational: [300.0, 300.0, 400.0]
      rotational: [10.0, 10.0, 10.0]
      time_varying:
        - {row: rz, col: z, amplitude: 200.0, omega_rad_s: 6.283185307179586, phase_rad: 0.0}
