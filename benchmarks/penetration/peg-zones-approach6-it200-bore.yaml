# peg-zones-approach-it200-bore.yaml with the approach zone out to 6 mm from the axis (issue 16): the
# overlaps it left over 5 µm at 0° were all the learned policy's tip face resting across the rim,
# its centre 2.6-5.8 mm from the axis (docs/physics.md, session 13).
extends: peg-zones-approach-it200-bore.yaml
name: peg-zones-approach6-it200-bore
physics:
  substep_zones:
    approach: {substeps: 5, band_mm: 5.5, above_mm: 0.1, below_mm: 0.3}   # assumption under test
