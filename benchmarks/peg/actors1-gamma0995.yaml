# tasks/peg.yaml with the classic DQN loop (one episode at a time, the learner acting at every step):
# the episodes-to-converge reference for issue 16's "parallel rounds must not cost more than 20 % more
# episodes than dqn.actors: 1" on today's default (γ 0.995; benchmarks/peg/actors1.yaml keeps γ 0.99,
# session 9's default). Measured in docs/results.md ("Training on both cores", session 14).
extends: ../../tasks/peg.yaml
name: peg-actors1-gamma0995
dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop
  pipeline: false
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
