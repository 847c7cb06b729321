# peg-zones-approach.yaml with the separating-axis test kept on the top face (issue 16): what the
# approach zone leaves at 0° is the tip face sliding across the rim in the top-face solver mode
# (5.6-7.2 µm under a learned policy's 12 N, docs/physics.md); SAT gives the face-on-face contact its
# whole manifold instead of GJK's point per step
extends: peg-zones-approach.yaml
name: peg-zones-approach-sat
physics:
  surface:
    solver_iterations: 60
    enable_sat: true                # assumption under test
