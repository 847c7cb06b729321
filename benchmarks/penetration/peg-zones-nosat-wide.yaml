# docs/physics.md "Where the sub-steps' cost goes": peg-zones-nosat.yaml with a wider mouth band
# (0.6 mm: a learned policy moves into the 0.35 mm band within one step) and 60 solver iterations
# on the top face (20 let a learned policy pressing at ≈13 N sink up to 19 µm while sliding)
extends: peg-zones-nosat.yaml
name: peg-zones-nosat-wide
physics:
  substep_zones:
    mouth: {substeps: 10, band_mm: 0.6, above_mm: 0.1, below_mm: 0.3}
    touchdown: {substeps: 3, height_mm: 0.05}
  surface:
    solver_iterations: 60           # assumption under test
    enable_sat: false
