# docs/physics.md "Sub-steps where the step matters": tasks/peg.yaml with Bullet sub-steps where the
# 1 ms step lets the part overlap the hole, the plain 1 ms step elsewhere: 10 at the bore's mouth (the
# tip face's edge within 0.35 mm of the rim, down to the chamfer's end 0.3 mm under the top face) and
# 3 for the landing (the tip face's lowest point less than 0.05 mm over the top face)
extends: ../../tasks/peg.yaml
name: peg-zones
physics:
  substep_zones:
    mouth: {substeps: 10, band_mm: 0.35, above_mm: 0.1, below_mm: 0.3}
    touchdown: {substeps: 3, height_mm: 0.05}
