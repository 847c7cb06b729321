# The intended K1 designed from K2's deformations, rotated by -45° about z (DESIGN §1): a 1 N contact
# force along z moves the tip equally toward +x and -y, (+0.972, -0.972, +2.625) mm.
name: K1
axes:
  x:  {wrench: 1.0, deformation_mm_mrad: [2.625, 0.0, 1.375, 0.0, 0.0, 0.0]}
  y:  {wrench: 1.0, deformation_mm_mrad: [0.0, 1.25, 0.0, 0.0, 0.0, 0.0]}
  z:  {wrench: 1.0, deformation_mm_mrad: [1.375, 0.0, 2.625, 0.0, 0.0, 0.0]}
  rx: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 20.0, 0.0, 0.0]}
  ry: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 0.0, 20.0, 0.0]}
  rz: {wrench: 1.0, deformation_mm_mrad: [0.0, 0.0, 0.0, 0.0, 0.0, 20.0]}
rotate: {axis: z, angle_deg: -45.0}
