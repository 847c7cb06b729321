# tasks/gear.yaml with a force cost in the reward (issue 18's force peaks): the last reward loses
# 0.1 per N by which the episode's peak 10 ms-mean force exceeded 10 N (not the paper's reward).
extends: no-force-cost.yaml            # tasks/gear.yaml at 8229c5b
name: gear-force-cost0.1
reward:
  force_cost_per_N: 0.1             # assumption: a 14 N landing costs 0.4 of a ≈0.65 success reward
  force_soft_limit_N: 10.0          # the oracle's criterion (issue 6)
  force_cost_at: end                # all of it in the last reward
