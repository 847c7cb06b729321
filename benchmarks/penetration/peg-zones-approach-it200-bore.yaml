# docs/physics.md "The default's learned policy, and a second, wider mouth": peg-zones-approach-it200.yaml
# (200 iterations on the top face, which cleared the tip face sinking at the rim in three episodes)
# with a bore zone for the other mechanism left over 5 µm: a tilted part straightening in the bore
# strikes the wall within one step (6.7-8.8 µm at 1.1-3.0 mm deep, 0.07-0.5° tilt; issue 16).
extends: peg-zones-approach-it200.yaml
name: peg-zones-approach-it200-bore
physics:
  substep_zones:
    bore: {substeps: 4, depth_mm: 3.5, min_tilt_deg: 0.05}   # assumption under test
