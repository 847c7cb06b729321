# tasks/peg.yaml with demonstrations (session 22): every 5th training episode is acted by the
# privileged oracle (it knows the true hole; the learner still sees only the paper's 8 numbers and
# takes the oracle's transitions like its own; the greedy policy never sees the oracle). demos.yaml
# measured this with session 12's learner (one network, ε-greedy, γ 0.99, 4 s); here it is the
# default's learner. 100 of the 500 episodes are demonstrations. Measured in
# docs/peg-evaluation.md ("Session 22").
extends: ../../tasks/peg.yaml
name: peg-demos-default
dqn:
  demo_every: 5                     # assumption: not the paper's; the variant's one change (20 % demonstrations)
