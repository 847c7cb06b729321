# tasks/peg.yaml with a wider Q-network and larger minibatches: 128 × 128 hidden units instead of
# 64 × 64 and 256 transitions a gradient step instead of 64. Issue 15: the default's misses on the
# ±3 mm hole-error grid are a few cells per seed where the greedy search sits still or heads away
# (all timeouts); does more capacity and less gradient noise make the search map less seed-dependent?
extends: _before-session20.yaml
name: peg-wide-net
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  hidden: [128, 128]                # assumption: the variant's first change
  batch_size: 256                   # assumption: the variant's second change
