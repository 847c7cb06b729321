# peg-zones-approach10x2-deep.yaml with the mouth zone's band widened from 0.6 to 1.0 mm. With a policy
# that was not the one the zones were tuned on (session 14's seed 3 of tasks/peg.yaml, trained with the
# pinned kernels), two 2° episodes of 100 left 5.91 and 7.49 µm, the tip 1.10–1.18 mm from the axis and
# the part tilted 0.65–1.30°: just outside the 0.6 mm band (rim radius 0.51 + 0.6 = 1.11 mm), in the
# approach zone's 2 sub-steps. With 1.0 mm they read 2.25 and 1.25 µm (issue 16, session 14;
# docs/physics.md). tasks/peg-faithful.yaml is peg-zones-mouth10-ce30.yaml, which adds a chamfer-end zone.
extends: peg-zones-approach10x2-deep.yaml
name: peg-zones-mouth10
physics:
  substep_zones:
    mouth: {substeps: 10, band_mm: 1.0, above_mm: 0.1, below_mm: 0.3}   # assumption under test
