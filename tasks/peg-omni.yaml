# Beyond the paper (issue 15, item 4): no deliberate offset. The paper's precondition 2 starts the peg
# at (-3, +3) mm from the believed hole so that the true hole always lies toward +x and -y, the only
# directions its K1-K3 slide. This variant starts straight over the believed hole and gives the agent
# an action for every direction: K1 rotated to the four diagonals, K2 and K3 mirrored, and K4.
# Everything else (cell, controller, K_r 0.75, 10 mm/s, tilt 0-2°, DQN) is tasks/peg.yaml's; the episode
# stays 3 s (below), where this variant's results were measured.
extends: peg.yaml
name: peg-omni
description: Peg-in-hole, 20 µm clearance, start over the believed hole, hole error uniform in a 3 mm disc, 9 actions (4 diagonal K1, ±x K2, ±y K3, K4).

stiffness:
  # The paper's K1-K4 are inherited unchanged from peg.yaml (K1 = K2 rotated -45°); the five below are
  # rotated copies (T K Tᵀ, T = diag(R_z, R_z)), so every slide matrix has the same compliance, only
  # turned: under the contact force +1 N f_z each deflects the tip 1.375 mm sideways (and 2.625 mm up)
  # in its note's direction (`stiffrl design-stiffness tasks/peg-omni.yaml`; tests/test_omni.py).
  matrices:
    K1+x+y:
      derive: {from: K2, rotate: {axis: z, angle_deg: 45.0}}     # assumption: the paper's K1 recipe turned to the +x+y diagonal
      note: "slide toward +x and +y under a contact force (K2 rotated +45°)"
    K1-x+y:
      derive: {from: K2, rotate: {axis: z, angle_deg: 135.0}}    # assumption: likewise, the -x+y diagonal
      note: "slide toward -x and +y under a contact force (K2 rotated +135°)"
    K1-x-y:
      derive: {from: K2, rotate: {axis: z, angle_deg: -135.0}}   # assumption: likewise, the -x-y diagonal
      note: "slide toward -x and -y under a contact force (K2 rotated -135°)"
    K2-x:
      derive: {from: K2, rotate: {axis: z, angle_deg: 180.0}}    # assumption: K2 mirrored (x → -x)
      note: "slide toward -x (K2 rotated 180°)"
    K3+y:
      derive: {from: K3, rotate: {axis: z, angle_deg: 180.0}}    # assumption: K3 mirrored (y → -y)
      note: "slide toward +y (K3 rotated 180°)"
  # assumption: action order — the paper's four first (indices 0-3 as in peg.yaml), then the new five
  actions: [K1, K2, K3, K4, K1+x+y, K1-x+y, K1-x-y, K2-x, K3+y]

initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
  offset:
    kind: fixed
    center_mm: [0.0, 0.0]           # assumption: start straight over the believed hole (no deliberate offset: the paper's precondition 2 dropped)
    half_width_mm: [0.0, 0.0]
  hole_error:                       # true hole − believed hole, never observed
    distribution: disc              # assumption: uniform over the disc (in area): every direction equally likely
    radius_mm: 3.0                  # assumption: the paper's 3 mm error bound, now in any direction
  # tilt_deg: [0, 2] from peg.yaml (one policy for 0° and 2°)

dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop, where this variant was measured (peg.yaml learns from pipelined rounds of 4 since session 10)
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)

oracle:
  # assumption: the privileged oracle picks, from the true hole position, the slide matrix whose deflection
  # under +1 N f_z points closest to the hole (an axis within align_mm counts as aligned), K4 once captured;
  # the thresholds are peg.yaml's. The roles oracle (mode: roles) assumes the hole lies toward +x/-y.
  mode: direction
  # assumption: K4 on the lateral capture alone (peg.yaml: also once the tip is 0.05 mm below the hole top,
  # wherever it is). At zero offset the episode tilts the peg as if the hole were toward +x (its face's low
  # edge on the -x side), so a hole toward -x meets that low edge first: that edge drops over the rim, the tip's centre dips 0.06-0.1 mm below the top 1.3 mm
  # off the axis, the depth rule switched to K4 there and the peg stayed on the rim (2° grid: e = (-2, 0),
  # (-3, 0), (-2, 2) mm timed out); sliding on to the capture radius inserted them
  inserted_depth_mm: null

termination:
  max_steps: 150                    # assumption: 3 s, where this variant was trained and measured (docs/peg-evaluation.md); tasks/peg.yaml went to 4 s in session 9 for the start 4.2 mm away, this one starts over the believed hole (≤ 3 mm to go)
