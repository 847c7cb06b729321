# Variant of peg.yaml with a soft rotational block K_r = 0.75 Nm/rad (the paper: 50). Under the
# insertion force the torque about the tip is capped near push × radius ≈ 0.04 Nm, far too little to
# turn a 5–50 Nm/rad rotational spring through a 2° tilt: with K_r = 50 or 5 every tilted peg wedged
# ≈1.2 mm deep (two-point contact, friction holding more than the push). See the README's tilt study.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-soft-rot
description: Peg-in-hole with a soft rotational admittance (K_r = 0.75 Nm/rad) for tilted starts.
stiffness:
  rotational_default: [0.75, 0.75, 0.75]   # assumption: lets a 2° tilt straighten under ≈0.04 Nm
