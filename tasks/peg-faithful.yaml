# tasks/peg.yaml with the physics that keeps the part within 5 µm of the hole at every tick (issue 16,
# part 1): Bullet sub-steps, chosen from the part's true pose every tick, where the 1 ms step lets it
# overlap the hole by tens of µm within one step; the plain step everywhere else. Measured over 100
# episodes a row with the every-tick audit (`--penetration-audit`; docs/physics.md, "A bore zone, and
# the tip face across the rim"): worst overlap 4.17 / 3.17 µm for the default's learned policy (0° / 2°),
# 2.23 / 2.76 µm for the oracle, against 70–148 µm at the plain step; success, execution time and
# peak force within noise of tasks/peg.yaml's. The price: 1.4× real time per CPU second against 4.4×
# (docs/physics.md, "Where the zones' time goes"), so tasks/peg.yaml keeps the plain step for training
# and this file is for evaluating what a policy does to the part: a policy trained on tasks/peg.yaml
# runs on it (the same state, actions and episodes). It is benchmarks/penetration/peg-zones-mouth10-ce30.yaml
# but for the name (tested): peg-zones-approach10x2-deep.yaml, where the figures above were measured,
# with the mouth zone 1.0 mm wide instead of 0.6 and a chamfer-end zone, after two policies trained
# later left 7.5 µm just outside the narrower band and 9.9 µm at a 4° chamfer-end release; with both,
# those policies and the oracle stay under 4.4 µm in all six 100-episode rows (docs/physics.md,
# "Checked on policies the zones were not tuned on"). A zone is a measured mechanism, not a guarantee:
# audit a new policy (`--penetration-audit`).
extends: peg.yaml
name: peg-faithful
description: Peg-in-hole, 20 µm, as tasks/peg.yaml, with pose-scheduled sub-steps that keep the audited overlap under 5 µm at every tick.

physics:
  enable_sat: false                 # assumption: GJK/EPA only. SAT against the 192-vertex chamfer hull cost ten times over in a sub-stepped tick and left the overlaps as they were (docs/physics.md)
  surface:
    solver_iterations: 60           # assumption: 20 let the sliding tip face sink 19 µm into the top face under the learned policy's 13 N
    enable_sat: false
  substep_zones:                    # assumption: all of it — where the 1 ms step was measured to let the part into the hole (docs/physics.md)
    mouth: {substeps: 10, band_mm: 1.0, above_mm: 0.1, below_mm: 0.3}     # the chamfer hopping on the rim and its end crossing the top face, and a tilted tip face leaning into the mouth
    approach: {substeps: 2, band_mm: 9.1, above_mm: 0.1, below_mm: 0.3}   # the tip face resting across the rim, out to where it stops overlapping the bore
    chamfer_end: {substeps: 30, above_mm: 0.1, below_mm: 0.1}             # a strongly tilted part's chamfer end crossing the top face
    touchdown: {substeps: 3, height_mm: 0.05}                             # the landing on the top face
    bore: {substeps: 4, depth_mm: 10.5, min_tilt_deg: 0.02}               # a tilted part straightening in the bore
