# tasks/peg.yaml with every evaluated network kept (dqn.keep_snapshots), as the Polyak-averaged greedy
# policy (dqn.average_tau 0.001) was measured in session 15, before it became the default: these
# runs' training episodes are the online-network default's step for step; their evaluations,
# best.pt and snapshots are the averaged network's. Measured in docs/results.md ("A Polyak-averaged
# greedy policy", session 15) and docs/peg-evaluation.md.
extends: ../../tasks/peg.yaml
name: peg-average
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: 0.001                # assumption: a window of ≈ 1000 gradient steps (≈ 10 training episodes), the target network's period
  keep_snapshots: true              # every evaluated (averaged) network kept, for re-selection
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
