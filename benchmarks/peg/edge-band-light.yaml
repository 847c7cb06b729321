# benchmarks/peg/edge-band.yaml with a lighter share (session 22): each axis draws from the band
# |e| in [2.5, 3.5] mm with probability 0.15 (0.4 in edge-band.yaml, which was behind the default on
# three grids of four): the band gets 39 % of the draws per axis (29 % uniform), |e| in [2.75, 3] mm
# 10 % (7 %). Measured in docs/peg-evaluation.md ("Session 22"; seeds 3-5 in "Session 23": 94.6 % on
# the quick grids over seeds 1-5 against the default's 94.8 %, level).
extends: edge-band.yaml
name: peg-edge-band-light
initial:
  hole_error:
    edge_probability: 0.15          # assumption: not the paper's; the variant's one change
