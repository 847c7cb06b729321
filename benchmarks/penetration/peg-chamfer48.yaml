# tasks/peg.yaml with a 48-gon chamfer hull instead of 96 (issue 16 part 2: the hull's GJK support
# loops over its vertices in every contact query on the top face). Flats r(1 − cos(π/48)) inside the
# circle; the cylinder primitive above the chamfer is exact either way. Measured (docs/physics.md,
# session 12): 32 runs the oracle 5.23x real time per CPU second against 4.04x, but with 32, 48 or 64
# the phantom chamfer contact comes back (test_chamfer_contact_depth_is_real_in_the_default_world).
extends: ../../tasks/peg.yaml
name: peg-chamfer48
geometry:
  peg_chamfer_vertices: 48          # assumption under test (default 96)
