# peg-zones-approach.yaml with 200 solver iterations on the top face instead of 60 (issue 16): what the
# approach zone leaves at 0° is the tip face sliding across the rim in the top-face solver mode,
# sinking 5.6-7.2 µm under a learned policy's 12 N (docs/physics.md)
extends: peg-zones-approach.yaml
name: peg-zones-approach-it200
physics:
  surface:
    solver_iterations: 200          # assumption under test
    enable_sat: false
