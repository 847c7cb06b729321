# benchmarks/peg/focus.yaml with a sharper choice of cells: a cell's weight is the cube of its
# failure rate (dqn.focus.power 3), so the focused half of the training episodes goes to the few
# cells that fail most instead of (nearly) evenly — session 15's flat rates moved the outer ring's
# share only from 50 to 58 %. Measured in docs/peg-evaluation.md ("Session 16").
extends: focus.yaml
name: peg-focus-sharp
dqn:
  focus:
    fraction: 0.5                   # assumption: as focus.yaml
    bins: 7                         # assumption: as focus.yaml
    window: 10                      # assumption: as focus.yaml
    power: 3.0                      # assumption: weight = failure rate cubed (a cell failing half its episodes weighs 216 times one failing 1 in 12)
