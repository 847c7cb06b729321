# A stiffness design spec for `stiffrl design-stiffness --spec`: for each axis, the deformation the
# admittance model should settle at (x y z in mm, rx ry rz in mrad) under the expected wrench on that
# axis (N or Nm). K = [k_inv_x ... k_inv_rz]^-1 with k_inv_j = deformation_j / wrench_j (paper Sec. III-C).
# This one is the paper's K2: a 1 N contact force along z moves the tip +1.375 mm in x (and 2.625 mm up).
name: K2
axes:
  x:  {wrench: 1.0, deformation_mm_mrad: [2.625, 0.0, 1.375, 0.0, 0.0, 0.0]}
  y:  {wrench: 1.0, deformation_mm_mrad: [0.0, 1.25, 0.0, 0.0, 0.0, 0.0]}
  z:  {wrench: 1.0, deformation_mm_mrad: [1.375, 0.0, 2.625, 0.0, 0.0, 0.0]}
  rx: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 20.0, 0.0, 0.0]}
  ry: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 0.0, 20.0, 0.0]}
  rz: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 0.0, 0.0, 20.0]}
