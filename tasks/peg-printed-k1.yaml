# Variant of peg.yaml with K1 exactly as printed in the paper. The printed matrix moves the tip
# (+0.968, -0.684, +1.936) mm under a 1 N contact force — 35° off the diagonal the text describes
# (DESIGN §1); kept to report results with both.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default (K_r 50, 5 mm/s, ±0.5 mm), so its results stay as measured
name: peg-printed-k1
description: Peg-in-hole with the paper's printed K1.
stiffness:
  matrices:
    K1:
      translational: [[525.0, 194.0, -194.0], [194.0, 662.0, 137.0], [-194.0, 137.0, 662.0]]   # paper, as printed
      note: "as printed in the paper"
