# tasks/peg.yaml with demonstrations (not the paper's): every 5th training episode is acted by the
# privileged oracle (it knows the true hole; the learner still sees only the paper's 8 numbers and
# takes the oracle's transitions like its own). Issue 15: the greedy search's misses are the
# corners of the hole-error grid, which ε-greedy exploration reaches with a success too rarely to
# learn them; the oracle inserts every cell. 100 of the 500 episodes are demonstrations.
extends: _before-session20.yaml
name: peg-demos
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  demo_every: 5                     # assumption: the variant's one change (20 % demonstrations)
