# Hard variant of peg.yaml: no chamfer on the peg tip (DESIGN §3: from (-3, +3) mm no switching
# policy inserted an unchamfered peg in the prototype).
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-unchamfered
description: Peg-in-hole, 20 µm clearance, unchamfered peg.
geometry:
  peg_tip_chamfer_mm: 0.0
