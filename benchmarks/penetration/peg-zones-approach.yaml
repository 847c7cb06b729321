# docs/physics.md "Sub-steps where the step matters": peg-zones-nosat-wide.yaml with a second,
# coarser mouth zone out to 2.5 mm from the axis (issue 16). A learned policy (issue 15's default,
# seed 1) pressing at 12-14 N overlapped the bore 13-66 µm in plain steps with its tip 1.1-2.4 mm
# from the axis, leaning into the mouth (the tip centre 5-80 µm under the top face): outside the
# 0.6 mm band of the wide mouth.
extends: peg-zones-nosat-wide.yaml
name: peg-zones-approach
physics:
  substep_zones:
    approach: {substeps: 5, band_mm: 2.0, above_mm: 0.1, below_mm: 0.3}   # assumption under test
