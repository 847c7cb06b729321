# docs/physics.md "Sub-steps where the step matters": tasks/peg.yaml with 10 Bullet sub-steps per 1 ms
# tick at the bore's mouth only (the tip face's edge within 0.35 mm of the rim to the chamfer's end
# 0.3 mm down), the plain 1 ms step elsewhere
extends: ../../tasks/peg.yaml
name: peg-mouth10
physics:
  substep_zones:
    mouth: {substeps: 10, band_mm: 0.35, above_mm: 0.1, below_mm: 0.3}
