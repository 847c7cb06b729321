# The default tasks/peg.yaml (session 20) with 30 % of the training episodes at the tilt range's top
# (2°, the paper's experiment (b)) as well as 30 % upright, the rest (40 %) uniform over 0–2°. Over
# five seeds the default inserted 97.4 % of the 0° quick grids but 92.2 % at 2° (seed 4: 76.2 %):
# 30 % upright and the rest uniform leaves one training episode in six tilted ≥ 1.5°. Measured in
# docs/peg-evaluation.md ("Session 21").
extends: ../../tasks/peg.yaml
name: peg-tilt-ends
description: The default task with 30 % of the training episodes at 2° and 30 % upright, the rest uniform 0-2°.
initial:
  tilt_top_probability: 0.3         # assumption: the paper's 2° experiment as often as the upright grasp; 0.3 mirrors the upright share, not tuned
