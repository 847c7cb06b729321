# tasks/peg.yaml trained (and its best.pt chosen) on hole errors uniform ±3.25 mm instead of ±3.5 mm:
# the reach of the ±3 mm grid's cells (±0.25 mm jitter). Issue 15: with the start at (−3, +3) mm no
# matrix slides toward −x or +y, so an error beyond −3 mm in x or +3 mm in y puts the hole behind the
# start; ±3.5 mm makes 1 − (6.5/7)² ≈ 14 % of the training and held-out episodes such starts, which
# the greedy evaluations choosing best.pt count as misses.
extends: _before-session20.yaml
name: peg-error325
initial:
  hole_error:
    distribution: square
    half_width_mm: 3.25             # assumption: the variant's one change
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
