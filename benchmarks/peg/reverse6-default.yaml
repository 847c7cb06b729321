# tasks/peg.yaml (the default since session 20) with two more actions that slide back: K2 mirrored
# (toward -x) and K3 mirrored (toward +y), six in all (session 23). The default's grid misses that do
# not loop end with the tip past the hole along an axis none of K1-K4 moves back along
# (docs/peg-evaluation.md, "Session 22"); the nine-action set from the same start
# (omni-paper-start.yaml) learnt more slowly in 500 episodes. Two reversing slides are the fewest
# actions that undo an overshoot on either axis. Not the paper's action set. Measured in
# docs/peg-evaluation.md ("Session 23"): 95.2 % on the quick grids over seeds 1-5 against the
# default's 94.8 %, ahead on five grids of ten: within the seeds' spread, not the default.
extends: ../../tasks/peg.yaml
name: peg-reverse6-default
stiffness:
  matrices:
    K2-x:
      derive: {from: K2, rotate: {axis: z, angle_deg: 180.0}}    # assumption: K2 mirrored (x → -x), as in tasks/peg-omni.yaml
      note: "slide toward -x (K2 rotated 180°)"
    K3+y:
      derive: {from: K3, rotate: {axis: z, angle_deg: 180.0}}    # assumption: K3 mirrored (y → -y), as in tasks/peg-omni.yaml
      note: "slide toward +y (K3 rotated 180°)"
  actions: [K1, K2, K3, K4, K2-x, K3+y]   # assumption: the paper's four first, so their indices are unchanged
