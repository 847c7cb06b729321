# tasks/peg.yaml with a wider Q-network and larger minibatches: 128 × 128 hidden units instead of
# 64 × 64 and 256 transitions a gradient step instead of 64. Issue 15: the default's misses on the
# ±3 mm hole-error grid are a few cells per seed where the greedy search sits still or heads away
# (all timeouts); does more capacity and less gradient noise make the search map less seed-dependent?
extends: ../../tasks/peg.yaml
name: peg-wide-net
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  hidden: [128, 128]                # assumption: the variant's first change
  batch_size: 256                   # assumption: the variant's second change
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
