# Variant of peg.yaml with the reference descending at 10 mm/s (peg.yaml: 5 mm/s). Execution time is
# set largely by the descent speed (DESIGN §3, sixth round): this variant shows how much.
extends: peg.yaml
name: peg-descent-10
description: Peg-in-hole, 20 µm, with a 10 mm/s reference descent.
trajectory:
  descent_speed_mm_s: 10.0          # assumption: twice peg.yaml's; DESIGN §3 saw impacts kick the peg sideways above 5 mm/s near contact
