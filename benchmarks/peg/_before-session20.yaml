# The base of the learner benchmarks measured before session 20: tasks/peg.yaml as it trained then —
# one network, ε-greedy, the tilt range alone, 4 s episodes. Each file that extends this one was
# measured with these four settings (and changes what its own comment says); tasks/peg.yaml took
# the bootstrapped heads, the held random actions, the 30 % upright share and 6 s in session 20
# (docs/peg-evaluation.md, "Session 20").
extends: ../../tasks/peg.yaml
name: peg-before-session20
dqn:
  bootstrap: null                   # one network (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy (tasks/peg.yaml holds its random actions since session 20)
initial:
  tilt_upright_probability: null    # the tilt range alone (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s (tasks/peg.yaml: 6 s since session 20)
