# tasks/peg.yaml with the hole error's outer band trained more often (session 22). The default's
# grid misses lie on the ±3 mm border ring (63 of 66 on session 20's 10-a-cell grids), which the
# evaluation grid weights as 24 of 49 cells while the uniform ±3.5 mm square puts |e| in
# [2.75, 3] mm on an axis in 7 % of its episodes. Here each axis draws from the band
# |e| in [2.5, 3.5] mm with probability 0.4 (else the uniform square): the band gets 57 % of the
# draws per axis (29 % uniform), |e| in [2.75, 3] mm 14 %. Measured in docs/peg-evaluation.md
# ("Session 22").
extends: ../../tasks/peg.yaml
name: peg-edge-band
initial:
  hole_error:
    edge_probability: 0.4           # assumption: not the paper's; a first guess
    edge_band_mm: 1.0               # assumption: the band 2.5-3.5 mm holds the grid's ±3 mm cells and their ±0.25 mm jitter
