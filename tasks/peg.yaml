# Peg-in-hole with 20 µm clearance — Oikawa et al. 2020, Sec. IV (the paper's first task).
# Every value the paper does not give is marked "# assumption"; DESIGN.md §3/§5 says where it came from.
# Units follow the key names (_mm, _um, _ms, _deg ...); unsuffixed values are SI.
name: peg
description: Peg-in-hole, 20 µm clearance, start at (-3, +3) mm from the believed hole, hole error up to ±3.5 mm, tilt 0-2° (30 % upright), 6 s episodes, K1-K4.
seed: 0

geometry:
  kind: peg_in_hole
  peg_diameter_mm: 10.05            # paper
  hole_diameter_mm: 10.07           # paper (20 µm clearance)
  peg_length_mm: 40.0               # assumption
  peg_mass_kg: 0.1                  # assumption
  peg_tip_chamfer_mm: 0.5           # assumption: 0.5 mm x 45°; 0.2 mm never captured, 1 mm gave larger impacts (DESIGN §3)
  hole_edge_chamfer_mm: 0.0         # assumption: plain hole edge
  hole_depth_mm: 20.0               # assumption
  hole_wall_mm: 12.0                # assumption
  hole_sides: 16                    # assumption: the hole is a regular 16-gon of flat walls in the simulator
  hole_position_m: [0.35, 0.0, 0.10]  # assumption: top centre of the nominal hole in the robot's base frame
  friction: 0.1                     # assumption: ground, lightly oiled steel. Bullet multiplies the two bodies' coefficients: the prototype's 0.3 on both ran at 0.09; dry 0.3 (tasks/peg-dry.yaml) stalls the search past the 3 s limit

physics:                            # assumption: all of it; unset keys take the measured defaults of docs/physics.md
  length_unit: mm                   # assumption: Bullet's margins are 0.001 world units; in mm they are 1 µm (DESIGN §3)
  substeps: 1                       # assumption: sub-stepping cost proportionally and bought nothing (DESIGN §3)
  contact_breaking_threshold: 1.0e-4  # assumption: sim units (0.1 µm here). The world default 0.02 (20 µm, the whole clearance) keeps chamfer contacts alive in the bore: the peg jammed 0.5 mm deep, 0/3 oracle; 1e-4 gave 3/3. Resting contact hops more at 1e-4 (docs/physics.md)
  surface:                          # assumption: cheaper solver while the tip face rests on the block's top face (the full 500 iterations + SAT apply once the tip face is within 0.1 mm of reaching into the bore)
    solver_iterations: 20           # assumption: that sticking many-point contact never converges, so it ran all 500 (1.7 ms a step); 20 kept 20/20 oracle and the touch-down-limited penetration (docs/physics.md)
    enable_sat: false               # assumption: SAT against the 192-vertex chamfer hull doubled the step cost there

robot:
  model: xarm6                      # assumption: a six-DOF arm like the paper's; the xArm6 ships with pybullet_data
  tool_offset_mm: 40.0              # assumption: flange to peg tip

grasp:
  kind: compliant                   # assumption: a rigid weld made impacts unphysical (DESIGN §3, fourth round)
  translational_stiffness_N_per_m: 2.0e4   # assumption
  translational_damping_ratio: 1.0  # assumption
  tilt_stiffness_Nm_per_rad: 5.0    # assumption: the fingers' rotational give about the grasp point (a real parallel gripper's pads let a held peg rock by a fraction of a degree under ≈0.05 Nm); with the soft K_r below, 5 Nm/rad inserted every 2°-tilted oracle episode over the ±3 mm hole-error corners (docs/peg-evaluation.md)
  tilt_damping_ratio: 0.7           # assumption
  torsion_stiffness_Nm_per_rad: 0.45  # assumption: the pads' give about the peg axis; stiffer went unstable at a 1 ms explicit step
  torsion_damping_ratio: 0.7        # assumption

sensor:
  tare_s: 0.1                       # assumption: the F/T reading is tared over the last 0.1 s of settling
  force_noise_N: 0.0                # assumption: noise-free
  torque_noise_Nm: 0.0              # assumption
  lowpass_hz: null                  # assumption: no sensor filter

controller:
  period_ms: 1.0                    # paper (T_s^c)
  kp: 500.0                         # paper: diag(500) x 6, 1/s²
  kd: 50.0                          # paper: diag(50) x 6, 1/s
  nominal_inertia: mass_matrix_diagonal  # assumption: the paper's J_n = diag(1.58, 2.08, 1.09, 0.081, 0.112, 0.035) belongs to its robot and diverges on the xArm6
  deriv_filter_hz: 12.0             # paper (g): the pseudo-differentiation cutoff (used for q̇ when velocity_source is pseudo)
  command_velocity: difference      # assumption: q̇_cmd as the backward difference of the 1 kHz command; the 12 Hz filter's lag made the peg oscillate wall to wall in the hole (40 N peaks vs 8 N)
  dob_cutoff_rad_s: 200.0           # assumption
  velocity_source: sim              # assumption: a 12 Hz pseudo-derivative of q made the DOB loop unstable here (DESIGN §3)

admittance:
  period_ms: 1.0                    # paper: 1 ms performed best (Table II)
  discretisation: exact             # assumption: zero-order-hold-exact discretisation of M ẍ + D ẋ + K x = F
  mass: [1.0, 1.0, 1.0, 0.01, 0.01, 0.01]  # assumption: kg, kg·m²
  damping_ratio: 2.5                # assumption: 1.0 oscillated in the hole; 2.0 and 2.5 worked (DESIGN §3)
  reanchor_on_switch: false         # the paper's method: the admittance state stays continuous across switches

stiffness:
  # assumption: K^r = 0.75 Nm/rad (the paper: diag(50, 50, 50), kept in tasks/peg-paper-kr50.yaml). Under the
  # insertion force the moment about the tip is capped near push × radius ≈ 0.04 Nm, which turns a 50 Nm/rad
  # spring by < 0.1°: every 2°-tilted peg wedged (oracle 0 %). The paper's robot gives rotationally in its
  # wrist and fingers where this simulated arm tracks rigidly; 0.75 lets the admittance straighten a 2° tilt
  # (tasks/peg-soft-rot.yaml, oracle 100 % at 2°, README "2° initial tilt")
  rotational_default: [0.75, 0.75, 0.75]
  matrices:
    K1:
      # The printed K1 ([[525,194,-194],[194,662,137],[-194,137,662]]) does not slide toward +x and -y
      # equally as the text says (DESIGN §1). Its entries are, to rounding, K2 rotated by -45° about z:
      # this is that rotation, the paper's own recipe. tasks/peg-printed-k1.yaml keeps the printed one.
      derive: {from: K2, rotate: {axis: z, angle_deg: -45.0}}
      note: "slide toward +x and -y under a contact force (derived from K2)"
    K2:
      translational: [[525.0, 0.0, -275.0], [0.0, 800.0, 0.0], [-275.0, 0.0, 525.0]]   # paper
      note: "slide toward +x"
    K3:
      translational: [[800.0, 0.0, 0.0], [0.0, 525.0, 275.0], [0.0, 275.0, 525.0]]     # paper
      note: "slide toward -y"
    K4:
      translational: [300.0, 300.0, 800.0]   # paper: diag(300, 300, 800)
      note: "insertion: soft in x-y, stiff in z"

trajectory:
  start_height_mm: 1.5              # assumption: start 1.5 mm above the hole's top surface
  descent_speed_mm_s: 10.0          # assumption: the search slides as fast as the descending reference preloads the admittance spring; at 5 mm/s the far corner of the ±3 mm hole-error grid (8.5 mm to go) needs 3.9 s. DESIGN §3 saw impacts kick the peg sideways above 5 mm/s; at 10 mm/s the oracle inserted every corner (tasks/peg-paper-kr50.yaml keeps 5 mm/s)
  travel_below_surface_mm: 20.0     # assumption: K1 slides the tip ≈0.52 × the reference's depth below the surface (K2's 275/525 coupling); the hole error's far corner (−6, +6) mm from the start's true offset needs ≥ 16 mm (at 12 mm the oracle timed out there, 0/2)
  settle_s: 0.3                     # assumption: settling before the episode clock starts (tare at its end)

initial:
  offset:
    kind: fixed
    center_mm: [-3.0, 3.0]          # paper: start at negative p_x, positive p_y, 3 mm from the believed hole
    half_width_mm: [0.0, 0.0]
  hole_error:                       # the paper's x-y stage: true hole − believed hole, never observed
    distribution: square            # assumption: uniform over the square
    half_width_mm: 3.5              # assumption: the paper evaluates errors up to ±3 mm on both axes; training reaches 0.5 mm beyond so the grid's edge cells are not the distribution's edge
  tilt_deg: [0.0, 2.0]              # assumption: uniform 0–2° per episode, so one policy serves the paper's 0° and 2° experiments
  tilt_upright_probability: 0.3     # assumption (since session 20): 30 % of the episodes upright (0°), the rest uniform 0–2°. A real cell's grasp is upright most often, and a uniform range holds the part exactly upright in no episode: the learner's weakest tilt was exactly 0°, where the flat tip face on the top face tells the least (quick grids 88.4 / 93.9 / 94.6 / 99.3 % at 0 / 0.5 / 1 / 2°, session 19's seed 3). 0.3 is a first guess, not tuned

state:
  xy_scale_m: 0.005                 # assumption: p_x, p_y divided by 5 mm (the paper feeds metres)
  goal_depth_mm: 10.0               # assumption: p_z^g, 10 mm below the hole top
  force_scale_N: [20.0, 20.0, 40.0] # paper: f^m
  torque_scale_Nm: [1.0, 1.0]       # paper: tau^m

reward:
  horizon_K: 500                    # paper: r = 1 - t/K on success, K = 500
  failure: -1.0                     # paper
  step_cost: -0.005                 # assumption: stalling is not free: a greedy policy that waits in K4 pays per 20 ms step (the paper's reward has no such term; with 0 the greedy checkpoints swung between 0/10 and 8/10)

termination:
  max_steps: 300                    # assumption: 6 s (since session 20; 4 s, 200, in sessions 9-19, kept by benchmarks/peg/average.yaml and the files measured then; the paper's K = 500 steps is 10 s). The grid's last misses were timeouts on the block's top face, the true hole 7-8.5 mm from the start: with the learner below, three seeds' quick grids (3 episodes a cell) insert 95.2-99.3 % at both tilts with 6 s against 76.2-99.3 % with 4 s, though seeds 4 and 5 with 6 s gave 76.2 / 91.8 % at 2° (97.3 / 100 % at 0°): over five seeds 2° became the weaker tilt on some (docs/peg-evaluation.md, session 20). With the paper's 500 steps and γ = 0.99 a greedy policy learned to stall (DESIGN §3, sixth round): the step cost and γ 0.995 keep a stall costly here. With 3 s (150, sessions 6-8, benchmarks/peg/steps150.yaml) the learned policies timed out on the top face in the grid's edge cells, and 4 s gained every seed cells (session 9)
  success_depth_mm: 10.0            # assumption
  success_lateral_mm: 1.0           # assumption: and the tip within 1 mm of the true hole axis (inside the hole)
  force_limit_N: 50.0               # assumption: damage limit
  torque_limit_Nm: 2.0              # assumption: damage limit
  limit_filter_ms: 10.0             # assumption: limits judged on a 10 ms mean (1 ms spikes come from rigid contact)
  lateral_limit_mm: 8.0             # assumption
  contact_threshold_N: 0.5          # assumption: contact time = first sample with |F| above this
  contact_signal: raw               # assumption: each 1 kHz sample (noise-free sensor); "mean" judges the 10 ms mean instead, for a noisy sensor whose raw samples cross 0.5 N in free flight
  search_depth_mm: 0.5              # assumption: search ends when the tip is 0.5 mm below the hole top

agent:
  period_ms: 20.0                   # paper (T_s^NN)

dqn:                                # assumption: all of it (DESIGN §5 starting values, then what made the greedy policy stable here)
  hidden: [64, 64]
  learning_rate: 5.0e-4             # DESIGN §5: 1e-3
  gamma: 0.995                      # DESIGN §5: 0.99 (kept by benchmarks/peg/actors4-pipeline.yaml). Three seeds with 0.995: grids 90.0/92.9/92.7 % (0°) and 93.1/97.8/93.3 % (2°) against 85.3/90.4/94.3 and 73.9/87.8/93.1 % with 0.99, every seed's greedy evaluations reaching 90 % (episodes 325-400; with 0.99 two seeds, at 200/225): a success 150 agent steps away is discounted by 0.47 instead of 0.22 (docs/results.md)
  buffer_size: 50000
  batch_size: 64
  target_sync_steps: 1000           # DESIGN §5: 500
  double: true                      # Double DQN targets: less overestimation of the waiting action
  n_step: 5                         # 5-step returns: the stall's cost and the success reach the search states sooner
  epsilon_start: 1.0
  epsilon_decay: 0.985              # ε ← β·ε per episode (the paper's rule; DESIGN §5: 0.98)
  epsilon_min: 0.02
  learning_starts: 500
  train_every_steps: 1
  grad_clip: 10.0
  eval_every_episodes: 25           # greedy evaluation on held-out seeds; best.pt is the best of these
  eval_episodes: 20
  actors: 4                         # assumption: episodes per round of actors (train --workers spreads a round over processes; the run is the same for any number); 1 = the classic loop (benchmarks/peg/actors1.yaml), the learner acts at every step
  pipeline: true                    # assumption: round r+1 is collected with the weights from before round r was learnt, while the learner learns round r, so no core waits for the learner (docs/actors.md). With γ 0.99, seeds 1/2/3, 500 episodes, --workers 2: 627/530/561 s, first greedy evaluation >= 90 % after episode -/225/200 (4.6/4.4 min), plateau (mean of the evaluations after episode 250) 0.63/0.83/0.89; actors: 1: -/-/250 and 0.79/0.64/0.91 in 940-1900 s (docs/results.md)
  average_tau: 0.001                # assumption: not the paper's: the greedy policy (evaluations, best.pt) is the Polyak average of the online network over ≈ 1000 gradient steps; the training episodes are unchanged (checked step for step on seeds 1-3). Over those seeds the greedy evaluations after episode 250 averaged 0.84/0.81/0.89 against 0.81/0.74/0.85 with the online network, and every seed reached 90 % (docs/results.md, session 15); null: the online network
  bootstrap:                        # assumption: not the paper's (since session 20): bootstrapped DQN, five Q-networks learnt side by side, one acting each training episode, greedy = their mean Q (docs/actors.md). The far corner of the hole-error grid needs K1 held ~105 agent steps before the contact tells anything; one consistent head per episode explores that where ε dithering does not
    heads: 5                        # assumption: Osband et al. used 10; 5 costs ≈ 1.4× a gradient step here
    mask_probability: 1.0           # assumption: every head learns from every transition (with 0.5 each learnt from half the data and learning slowed; docs/peg-evaluation.md, session 18)
  temporal_exploration:             # assumption: not the paper's (since session 20): an exploring step holds its random stiffness for n ~ zeta(mu) agent steps (εz-greedy). With the heads: quick grids 93.7 % over both tilts and five seeds against 84.3 % for the learner before (heads alone 89.4 %, held actions alone 85.6 %); docs/peg-evaluation.md, sessions 19-20
    mu: 2.0                         # assumption: Dabney et al.'s μ = 2: 61 % of the holds one step, 6 % ten or more
    max_steps: 10000                # assumption: no cap in practice (an episode is at most 300 steps)
  keep_snapshots: true              # every evaluated greedy network kept (snapshots/), for `stiffrl ensemble RUN --top 5` and benchmarks/reselect.py

oracle:                             # assumption: the privileged baseline's thresholds (DESIGN §3 prototype values)
  align_mm: 0.3
  capture_radius_mm: 0.4
  inserted_depth_mm: 0.05

spiral:                             # assumption: all of it — the scripted industrial baseline `--policy spiral` (not the paper's)
  stiffness: K4                     # assumption: fixed compliance, the paper's insertion matrix
  center: nominal                   # assumption: spiral about the nominal hole (moving there first); `start` spirals where the episode starts
  approach_speed_mm_s: 20.0         # assumption: reaches the nominal hole (4.2 mm) before the tip touches down (0.3 s)
  press_force_N: 3.0                # assumption: f_z threshold that starts the spiral. 10 episodes (--seed 7) each: 1.0 N 6/10 (timeouts: the held height leaves too little time to insert), 1.5 N 10/10 2.00 s, 3.0 N 10/10 2.00 s
  pitch_mm: 0.5                     # assumption: radius grows 0.5 mm a turn, about the tip chamfer's capture width
  speed_mm_s: 5.0                   # assumption: path speed, the descent speed
  drop_mm: 0.2                      # assumption: the tip 0.2 mm below where the spiral started = hole found

deploy:                             # the controller in the loop, `--policy tcp://HOST:PORT` (docs/protocol.md); not the paper's
  safe_action: K4                   # assumption: the watchdog's matrix, the paper's insertion stiffness (the paper's cell has no watchdog)
  reply_deadline_ms: null           # assumption: null = agent.period_ms (20 ms, the paper's NN-computer budget); wall clock, request sent → reply received
  on_late_reply: keep_last          # assumption: a late reply keeps the last K for that step (the late reply is discarded)
  on_lost_connection: safe          # assumption: a lost server switches to safe_action
  reconnect: true                   # assumption: after a lost connection, one reconnect try per agent step
