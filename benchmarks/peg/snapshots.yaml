# tasks/peg.yaml that keeps every greedy evaluation's network (snapshots/epNNNNN.pt in the run
# folder) for an ensemble of one run's networks (`stiffrl ensemble RUN_DIR`; issue 15). The run is
# the default's, episode for episode and weight for weight (tested): keeping snapshots changes
# nothing else.
extends: _before-session20.yaml
name: peg-snapshots
dqn:
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  keep_snapshots: true              # the variant's one change
