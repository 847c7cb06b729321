# peg-zones-approach6x2.yaml with the bore zone down the whole bore from 0.02° tilt: its learned-policy
# episode left over 5 µm at 0° was a plain step 9.87 mm deep at 0.03° (5.60 µm; issue 16, session 13).
extends: peg-zones-approach6x2.yaml
name: peg-zones-approach6x2-deep
physics:
  substep_zones:
    bore: {substeps: 4, depth_mm: 10.5, min_tilt_deg: 0.02}   # assumption under test
