# Variant of peg.yaml with dry steel friction μ = 0.3 (the prototype's nominal value, which it never
# simulated: Bullet multiplies both bodies' coefficients, so its 0.3 × 0.3 ran at 0.09). With μ = 0.3
# the K1 search stick-slips on the hole block's top face and most episodes run past the 3 s limit.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-dry
description: Peg-in-hole with dry friction μ = 0.3.
geometry:
  friction: 0.3                     # assumption: dry steel on steel
