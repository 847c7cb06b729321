# Variant of peg.yaml with the reference descending at 10 mm/s (peg.yaml: 5 mm/s). Execution time is
# set largely by the descent speed (DESIGN §3, sixth round): this variant shows how much.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-descent-10
description: Peg-in-hole, 20 µm, with a 10 mm/s reference descent.
trajectory:
  descent_speed_mm_s: 10.0          # assumption: twice peg-paper-kr50.yaml's (peg.yaml now descends at 10 mm/s too); DESIGN §3 saw impacts kick the peg sideways above 5 mm/s near contact
