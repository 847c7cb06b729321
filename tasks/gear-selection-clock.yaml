# The gear task before issue 18 (kept so the results measured on it stay reproducible): K5's sine
# on the selection clock — t restarts at 0 each time the agent switches to K5 — and greedy
# evaluations every 50 episodes. ε-greedy exploration broke its rocking (tasks/gear.yaml's
# time_varying_clock comment) and learning succeeded for some seeds only (issue 18).
extends: gear.yaml
name: gear-selection-clock
description: Gear onto a shaft, K5's rocking clock restarting at each selection (the gear task before issue 18).
stiffness:
  time_varying_clock: selection     # assumption: t of K5's 200·sin(ωt) = the time since K5 was selected
dqn:
  eval_every_episodes: 50           # assumption: a gear episode costs ≈2× a peg episode; fewer, smaller greedy evaluations
  eval_episodes: 10
reward:
  force_cost_per_N: 0.0             # the paper's reward (tasks/gear.yaml has a force cost since issue 18)
