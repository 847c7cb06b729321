# docs/physics.md "Where the sub-steps' cost goes": peg-zones.yaml with the separating-axis test
# (SAT) off everywhere. In the sub-stepped ticks SAT against the 192-vertex chamfer hull is the cost:
# without it the zones cost 3.22x real time per CPU second against 1.99x with it (plain 1 ms: 4.13x)
extends: peg-zones.yaml
name: peg-zones-nosat
physics:
  enable_sat: false                 # assumption under test: GJK/EPA only (the gear task's setting)
