# tasks/gear.yaml as it was at 8229c5b (issue 18's first round, docs/results.md "Learning on every
# seed (issue 18)", first table): the paper's reward without a force cost, 10-episode greedy evaluations.
extends: ../../tasks/gear.yaml
name: gear-no-force-cost
reward:
  force_cost_per_N: 0.0             # the paper's reward
dqn:
  eval_episodes: 10
