# tasks/peg.yaml with every evaluated network kept (dqn.keep_snapshots), as the Polyak-averaged greedy
# policy (dqn.average_tau 0.001) was measured in session 15, before it became the default: these
# runs' training episodes are the online-network default's step for step; their evaluations,
# best.pt and snapshots are the averaged network's. Measured in docs/results.md ("A Polyak-averaged
# greedy policy", session 15) and docs/peg-evaluation.md.
extends: _before-session20.yaml
name: peg-average
dqn:
  average_tau: 0.001                # assumption: a window of ≈ 1000 gradient steps (≈ 10 training episodes), the target network's period
  keep_snapshots: true              # every evaluated (averaged) network kept, for re-selection
