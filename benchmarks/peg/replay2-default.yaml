# tasks/peg.yaml with two gradient steps each time one is due (dqn.gradient_steps 2: a replay ratio
# of 2 minibatches per env step instead of 1; the target network and the average follow the
# gradient steps, so both move twice as often per env step). replay-ratio2.yaml measured it on
# session 17's learner (88.8 % over six seeds against 84.8 %, a lead); here on the default's learner
# (session 22). Measured in docs/peg-evaluation.md ("Session 22").
extends: ../../tasks/peg.yaml
name: peg-replay2-default
dqn:
  gradient_steps: 2                 # assumption: not the paper's; the learner's work per episode doubles
