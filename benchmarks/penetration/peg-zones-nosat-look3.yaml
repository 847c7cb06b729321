# docs/physics.md "Where the sub-steps' cost goes": peg-zones-nosat.yaml with the zones also decided
# from the part's pose carried 3 steps ahead at its velocity
extends: peg-zones-nosat.yaml
name: peg-zones-nosat-look3
physics:
  substep_zones:
    mouth: {substeps: 10, band_mm: 0.35, above_mm: 0.1, below_mm: 0.3}
    touchdown: {substeps: 3, height_mm: 0.05}
    lookahead_ticks: 3              # assumption under test
