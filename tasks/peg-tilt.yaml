# The paper's tilted case for training: peg-soft-rot.yaml (K_r = 0.75 Nm/rad, which lets a tilted
# peg straighten) with every episode starting at a 2° tilt. The paper trained one policy for both
# cases; here the 0°-trained policy of peg.yaml inserted 46 % of 2° starts on peg-soft-rot.yaml.
extends: peg-soft-rot.yaml
name: peg-tilt
description: Peg-in-hole, 20 µm, soft rotational admittance, 2° initial tilt (training task).
initial:
  tilt_deg: 2.0                     # paper: the 2° tilted experiment; the sense is an assumption (the part's top leans away from the hole)
