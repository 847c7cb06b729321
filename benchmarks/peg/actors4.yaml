# tasks/peg.yaml learnt in rounds of 4 actor episodes (issue 16, part 3): `stiffrl train
# benchmarks/peg/actors4.yaml --workers 2` spreads each round over two processes; the run is the same
# for any --workers. What it costs in episodes to converge against actors: 1: docs/actors.md.
extends: ../../tasks/peg.yaml
name: peg-actors4
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 4                         # assumption: 4 episodes a round (2 per worker on 2 cores), each acting with the weights learnt from the rounds before
  pipeline: false                   # assumption: the learner learns a round after it is collected (no stale weights)
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
