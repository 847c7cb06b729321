# tasks/peg.yaml (the default since session 20: heads, held random actions, 30 % upright, 6 s) with the
# observation's force and torque scaled to the contact this cell makes on the block's top face instead
# of the paper's f^m = (20, 20, 40) N, tau^m = 1 Nm. While the oracle searches the ±3 mm grid it reads
# |f_x|, |f_y| 0.1-0.6 N, f_z 1.5-8 N and |tau| 1-25 mNm: 0.005-0.2 of a state number at the paper's
# scales against p_x, p_y of order 1 (docs/peg-evaluation.md, "What the contact tells on the top
# face"). state-scaled.yaml (session 8's learner) and state-scaled-average.yaml (session 18's) were no
# better; this file measures the scales with today's learner (session 23). The state is still the
# paper's 8 numbers, only their units differ. Measured in docs/peg-evaluation.md ("Session 23"):
# seed 1 94.6 % on the quick grids against the default's 98.6 %, behind on both tilts.
extends: ../../tasks/peg.yaml
name: peg-state-scaled-default
state:
  force_scale_N: [2.0, 2.0, 10.0]   # assumption: about the largest search-phase reading
  torque_scale_Nm: [0.05, 0.05]     # assumption: likewise
  bound: 50.0                       # assumption: the clip, past every termination limit at these scales (the 2 Nm torque limit is 40)
