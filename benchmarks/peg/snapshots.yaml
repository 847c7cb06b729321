# tasks/peg.yaml that keeps every greedy evaluation's network (snapshots/epNNNNN.pt in the run
# folder) for an ensemble of one run's networks (`stiffrl ensemble RUN_DIR`; issue 15). The run is
# the default's, episode for episode and weight for weight (tested): keeping snapshots changes
# nothing else.
extends: ../../tasks/peg.yaml
name: peg-snapshots
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  keep_snapshots: true              # the variant's one change
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
