# The default tasks/peg.yaml (session 20) with half the training episodes drawn where recent training
# episodes failed (dqn.focus, as benchmarks/peg/focus.yaml measured it on session 15's learner). The
# default's grid misses lie almost all on the grid's border (63 of 66 over three seeds and both tilts
# in the 10-a-cell grids, where |e| is within 0.25 mm of 3 mm; benchmarks/grid_rings.py), which the
# uniform ±3.5 mm square draws for one episode in seven per axis. Measured in docs/peg-evaluation.md
# ("Session 21").
extends: ../../tasks/peg.yaml
name: peg-focus-default
dqn:
  focus:
    fraction: 0.5                   # assumption: half the episodes focused, half from the task's distribution (focus.yaml's)
    bins: 7                         # assumption: 1 mm cells over the ±3.5 mm square, centred on the grid's cells
    window: 10                      # assumption: a cell's last 10 training episodes (focus.yaml's)
