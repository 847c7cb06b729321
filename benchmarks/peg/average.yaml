# tasks/peg.yaml with a Polyak-averaged greedy policy (dqn.average_tau): the held-out evaluations,
# best.pt and the snapshots are an exponential moving average of the online network's weights; the
# training episodes are those of tasks/peg.yaml (the online network explores and learns as before).
# Measured in docs/peg-evaluation.md ("A Polyak-averaged greedy policy", session 15).
extends: ../../tasks/peg.yaml
name: peg-average
dqn:
  average_tau: 0.001                # assumption: a window of ≈ 1000 gradient steps (≈ 10 training episodes), the target network's period
  keep_snapshots: true              # every evaluated (averaged) network kept, for re-selection
