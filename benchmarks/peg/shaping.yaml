# tasks/peg.yaml with potential-based reward shaping (Ng, Harada & Russell 1999; not the paper's).
# Issue 15: the greedy search's misses are fixed points on the top face — slid past the hole's axis or
# stopped 1-3 mm short of it — in the corners of the hole-error grid, which the sparse reward only
# reaches through a success 100+ agent steps later. Φ(s) = −0.05 × the tip's lateral distance (mm) from
# the *true* hole axis (privileged: in the reward only, never in the 8-number state), 0 at the end, so
# each step earns γΦ(s') − Φ(s) (≈ +0.01 for 0.2 mm toward the axis, twice the step cost) and an
# episode's return changes by −Φ(s₀), a constant of its start: every policy keeps its rank.
extends: _before-session20.yaml
name: peg-shaping
reward:
  shaping_per_mm: 0.05              # assumption: the variant's one change (0.3 over a 6 mm search against the success reward's ≈ 0.8)
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
