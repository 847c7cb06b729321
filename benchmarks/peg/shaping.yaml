# tasks/peg.yaml with potential-based reward shaping (Ng, Harada & Russell 1999; not the paper's).
# Issue 15: the greedy search's misses are fixed points on the top face — slid past the hole's axis or
# stopped 1-3 mm short of it — in the corners of the hole-error grid, which the sparse reward only
# reaches through a success 100+ agent steps later. Φ(s) = −0.05 × the tip's lateral distance (mm) from
# the *true* hole axis (privileged: in the reward only, never in the 8-number state), 0 at the end, so
# each step earns γΦ(s') − Φ(s) (≈ +0.01 for 0.2 mm toward the axis, twice the step cost) and an
# episode's return changes by −Φ(s₀), a constant of its start: every policy keeps its rank.
extends: ../../tasks/peg.yaml
name: peg-shaping
reward:
  shaping_per_mm: 0.05              # assumption: the variant's one change (0.3 over a 6 mm search against the success reward's ≈ 0.8)
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
