# The peg task with a fast joint position loop: the variant of the sampling-period study (README,
# "Sampling-period study") in which the paper's Table II trend appears while insertion still works —
# 1, 2 and 5 ms admittance periods insert with the force deviation growing, 20 ms goes unstable.
# With the paper's Kp = 500, Kd = 50 (a 22 rad/s position loop on the DOB-linearised joints) the
# admittance period made no difference here: the slow servo filters the admittance model's held
# output before it reaches the contact. The real cell's stiff gripper and sensor (far stiffer than the
# 2·10⁴ N/m grasp spring, which cannot be made stiffer than ≈3·10⁴ N/m at a 1 ms explicit step) raise
# the force loop's bandwidth the same way a faster servo does here.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-fast-servo
description: Peg-in-hole with a 100 rad/s joint position loop and admittance damping ratio 2 (sampling-period study variant).
controller:
  kp: 10000.0                       # assumption (not the paper's 500): a 100 rad/s position loop, 1/s²
  kd: 200.0                         # assumption (not the paper's 50): damping ratio 1 with kp, 1/s
admittance:
  damping_ratio: 2.0                # assumption: 2.0 also inserts (DESIGN §3; peg.yaml: 2.5); at 2.5 the 1-5 ms deviations did not grow monotonically
