# Gear insertion with teeth alignment — Oikawa et al. 2020, Sec. IV (the paper's second task):
# a grasped spur gear goes onto a fixed shaft (20 µm clearance, 10 mm shaft) and must mesh with two
# pre-fixed gears whose angles are unknown. K1-K4 find the shaft; K5 rocks the gear about z under the
# insertion force until the teeth fall into mesh. Every value the paper does not give is "# assumption".
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: gear
description: Gear onto a fixed shaft with 20 µm clearance, meshing with two fixed gears; K1-K5.

geometry:
  kind: gear
  module_mm: 2.0                    # assumption
  teeth: 20                         # assumption
  face_width_mm: 10.0               # assumption
  backlash_mm: 0.1                  # assumption: per mesh (teeth thinned 0.05 mm at the pitch circle)
  tooth_end_chamfer_mm: 0.2         # assumption
  gear_mass_kg: 0.1                 # assumption
  bore_diameter_mm: 10.07           # paper: 20 µm clearance on a 10 mm shaft (10.05 assumed as for the peg)
  bore_segments: 16                 # assumption: the bore as 16 flat segments (never one concave mesh)
  shaft_diameter_mm: 10.05          # paper/assumption, see bore_diameter_mm
  shaft_tip_chamfer_mm: 0.5         # assumption
  shaft_height_above_gears_mm: 3.0  # assumption: the shaft top stands 3 mm above the fixed gears' faces
  shaft_position_m: [0.35, 0.0, 0.10]  # assumption
  fixed_gear_teeth: 20              # assumption
  fixed_gear_offsets_mm: [[-40.0, 0.0], [40.0, 0.0]]  # assumption: centre distance = module x teeth
  fixed_gear_phase_range_deg: 9.0   # assumption: one random phase in ±9° (half a tooth), shared so one yaw meshes both
  friction: 0.1                     # assumption: as the peg task (lightly oiled steel; Bullet multiplies the pair's coefficients: the gear carries 1). The prototype's 0.3 on both bodies ran at 0.09

physics:
  substeps: 3                       # assumption: 3 Bullet sub-steps per 1 ms tick. With 1, tooth contacts missed for a step (the contact breaking threshold 1e-4 mm creates no point before the surfaces meet; a larger one jammed the bore on the shaft chamfer: 0/3 at 0.002 and 0.01 mm) let the gear chatter on the tooth tops into 13-89 µm of overlap; with 3, ≤ 2.7 µm (README "Gear insertion")
  enable_sat: false                 # assumption: SAT between the tooth hulls cost 5.1-5.3 ms a step with the gear resting on the tooth tops (40 hull pairs), GJK 0.55 ms; the seat/rest checks (tests/sim/test_gear_physics.py) pass without it
  surface: null                     # the top-face solver mode is the peg cell's; the gear cell runs one setting throughout

admittance:
  damping_ratio: 3.0                # assumption: the gear task's (peg.yaml: 2.5). The bore drops 2.5 mm off the shaft chamfer onto the tooth face under the preload the search stored in x_adm; the landing's 10 ms-mean force ≈ 2·K_z·x_adm + M·v/10 ms grows with the search time (2.5: 9.98 N landing 2.57 s into the episode). Oracle, 18 episodes (README "Gear insertion"): 2.5 max 10.0 N, 3.0 max 8.7 N (median +0.05 s), 4.0 max 7.6 N (median +0.19 s)

grasp:                              # the peg's grasp (peg.yaml). Measured, oracle, 8 episodes each (seed 1): torsion 0.45 Nm/rad 8/8; 9.3 Nm/rad (the prototype's) 7/8, the meshed gear stuck above the seat: the rocking winds the torsion spring against the locked teeth (0.8 Nm, ≈40 N on the flanks) and flank friction outweighs the push
  torsion_stiffness_Nm_per_rad: 0.45  # assumption (peg.yaml's)

stiffness:
  matrices:
    K5:
      translational: [300.0, 300.0, 400.0]   # paper: diag(300, 300, 400)
      rotational: [5.0, 5.0, 5.0]   # assumption: at the paper's 50 Nm/rad the rocking saturates near 2.5° (DESIGN §3, seventh round)
      time_varying:
        - {row: rz, col: z, amplitude: 200.0, omega_rad_s: 6.283185307179586, phase_rad: 0.0}  # paper: 200·sin(ωt); ω = 2π rad/s is an assumption
      note: "teeth alignment: rocks the gear about z under the insertion force"
  time_varying_clock: episode       # assumption: the paper's sin(ωt) does not say what t is; here the controller's episode clock (the 1 kHz loop generates the sine from the episode start, K5 taps it when selected). With "selection" (the clock restarts at each switch to K5) ε-greedy exploration breaks the rocking: the oracle with its actions replaced at random with probability ε seated 8/8, 8/8, 4/8 at ε 0, 0.1, 0.3 (alignment 0.94, 1.36, 1.16 s) against 8/8, 8/8, 8/8 (0.87, 0.85, 0.88 s) on the episode clock (benchmarks/gear_exploration.py; README "Gear insertion")
  actions: [K1, K2, K3, K4, K5]

trajectory:
  travel_below_surface_mm: 18.0     # assumption: the reference stops 5 mm below the seat (13 mm below the shaft top): the prototype's 12/12 (stopping at the seat, meshed gears stuck above it while rocking, 11/12)

state:
  goal_depth_mm: 13.0               # assumption: p_z^g, the seat: 3 mm of shaft above the fixed gears + the 10 mm face

termination:
  max_steps: 250                    # assumption: 5 s; alignment adds ≈1 s to the peg task's search and insertion
  success_depth_mm: 12.8            # assumption: seated = the gear's bottom face within 0.2 mm of the seat (13 mm below the shaft top); success also needs the teeth meshed (yaw within 1° of a meshing yaw)

reward:                             # not the paper's reward: its 1 − t/K does not see the force
  force_cost_per_N: 0.1             # assumption: the steps that raise the episode's peak 10 ms-mean force above the soft limit pay 0.1 per N they add (a 14 N landing: 0.6, about a success's reward). Without it the learned policies landed on the tooth face with the preload a long search stores in the admittance deviation (doubled when they landed in K4, z 800 N/m) and peaked above 10 N in 28, 56, 2, 52 of 100 held-out episodes (seeds 2, 3, 4, 8); the same 0.1 paid in the last reward (benchmarks/gear/force-cost0.1.yaml) left 34 of 100. With this, seeds 2, 3, 8 peaked above 10 N in 2, 1, 2 of 100 and seated 99, 100, 100 % (docs/results.md "Gentle landings")
  force_soft_limit_N: 8.0           # assumption: 2 N under the oracle's 10 N criterion (the oracle's max 9.3 N), so a policy that keeps clear of the cost keeps clear of the criterion
  force_cost_at: peak               # assumption: paid in the step that raises the peak, where the landing is decided, not 100 steps later in the last reward (γ = 0.99)

dqn:
  eval_every_episodes: 25           # assumption: as the peg task's; a gear episode costs ≈2× a peg episode
  eval_episodes: 20                 # assumption: as the peg task's. With 10, seed 2's best.pt (10/10 at episode 100) seated 78 of 100 held-out episodes: ten episodes do not see a 22 % failure rate

oracle:
  capture_radius_mm: 0.3            # assumption: K4 within 0.3 mm of the shaft axis on both axes (peg.yaml: 0.4). At 0.4 the square's corner is 0.57 mm off, beyond the 0.5 mm chamfer: the bore rim rested on the shaft's top face at (-0.39, +0.39) mm in K4, which does not slide, until the timeout (measured: the first episode of `evaluate --seed 204`; README "Gear insertion")
  alignment_action: K5              # assumption: the privileged oracle switches to K5 once the bore is on the shaft
  alignment_depth_mm: 0.1           # assumption: ... 0.1 mm below the shaft top, on the chamfer (the prototype's oracle: 0.7 mm, 9/10). At 0.7 K4 (z 800 N/m) still held the 9-10 mm the search stored in x_adm as the bore wedged at the chamfer's end (0.5 mm): 10.2-11.4 N; K5's z 400 halves that
