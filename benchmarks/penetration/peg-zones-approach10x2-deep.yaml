# peg-zones-approach6x2-deep.yaml with the approach zone out to where the tip face stops overlapping
# the bore (0.51 + 9.1 mm = bore radius + tip-face radius): the oracle episode it left over 5 µm at 0° slid
# with its tip face across the rim 8.59 mm from the axis (5.17 µm; issue 16, session 13).
extends: peg-zones-approach6x2-deep.yaml
name: peg-zones-approach10x2-deep
physics:
  substep_zones:
    approach: {substeps: 2, band_mm: 9.1, above_mm: 0.1, below_mm: 0.3}   # assumption under test
