# peg-zones-approach6-it200-bore.yaml at 2 sub-steps out to 6 mm and the top-face mode back at 60
# iterations: a cheaper try of the same remedy (issue 16, session 13).
extends: peg-zones-approach6-it200-bore.yaml
name: peg-zones-approach6x2
physics:
  substep_zones:
    approach: {substeps: 2, band_mm: 5.5, above_mm: 0.1, below_mm: 0.3}   # assumption under test
  surface:
    solver_iterations: 60           # assumption under test
    enable_sat: false
