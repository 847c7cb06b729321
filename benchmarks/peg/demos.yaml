# tasks/peg.yaml with demonstrations (not the paper's): every 5th training episode is acted by the
# privileged oracle (it knows the true hole; the learner still sees only the paper's 8 numbers and
# takes the oracle's transitions like its own). Issue 15: the greedy search's misses are the
# corners of the hole-error grid, which ε-greedy exploration reaches with a success too rarely to
# learn them; the oracle inserts every cell. 100 of the 500 episodes are demonstrations.
extends: ../../tasks/peg.yaml
name: peg-demos
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  demo_every: 5                     # assumption: the variant's one change (20 % demonstrations)
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
