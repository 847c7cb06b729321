# benchmarks/peg/temporal-bootstrap.yaml with 30 % of the training episodes held upright (0°), the
# rest uniform over 0–2° as before. That learner's weak tilt was exactly 0° (its quick grids rose
# 88.4 / 93.9 / 94.6 / 99.3 % at 0 / 0.5 / 1 / 2°, seed 3): a flat tip face on the block's top face
# tells the least, and a uniform range holds the part exactly upright in no episode. Measured in
# docs/peg-evaluation.md ("Session 20").
extends: temporal-bootstrap.yaml
name: peg-temporal-bootstrap-upright
initial:
  tilt_upright_probability: 0.3     # assumption: a real cell's grasp is upright most often; 0.3 is a first guess, not tuned
