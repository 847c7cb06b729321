# The default task before issue 15 (kept so its README results stay reproducible): the paper's
# rotational stiffness K_r = diag(50, 50, 50) Nm/rad, a 5 mm/s descent, the reference 12 mm below the
# surface, a 4 s limit, 0° tilt and only a ±0.5 mm hole error. A 2°-tilted peg wedges here (oracle
# 0 %), and the far cells of the ±3 mm hole-error grid are out of reach in 4 s.
extends: peg.yaml
name: peg-paper-kr50
description: Peg-in-hole, 20 µm, the paper's K_r = 50 Nm/rad, start (-3, +3) mm, hole error ±0.5 mm, 0° (the pre-issue-15 default).
stiffness:
  rotational_default: [50.0, 50.0, 50.0]   # paper: K^r = diag(50, 50, 50) Nm/rad
trajectory:
  descent_speed_mm_s: 5.0           # assumption: faster approaches kicked the peg sideways (DESIGN §3)
  travel_below_surface_mm: 12.0     # assumption: the reference stops 12 mm below the surface
initial:
  tilt_upright_probability: null    # its tilt is fixed below (tasks/peg.yaml holds 30 % of its range's episodes upright since session 20)
  hole_error:
    distribution: square            # assumption: true hole = nominal + uniform ±0.5 mm per axis
    half_width_mm: 0.5
  tilt_deg: 0.0                     # paper: 0° (2° in the tilted experiment)
termination:
  max_steps: 200                    # assumption: 4 s (see peg.yaml's history, DESIGN §3)
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop (the learner acts at every step), where this task's results and those of every task extending it (gear, smoke, conventional, ...) were measured; peg.yaml learns from pipelined rounds of 4 since session 10
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
