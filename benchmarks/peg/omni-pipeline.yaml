# tasks/peg-omni.yaml (nine actions, the start over the believed hole, the hole error uniform in a
# 3 mm disc) learnt as tasks/peg.yaml learns since session 10: pipelined rounds of 4 actor episodes,
# γ = 0.995, and tasks/peg.yaml's 4 s episodes. Issue 15 item 4 was measured on peg-omni.yaml with
# the classic loop, stopped at 250 episodes; this is the full 500-episode training with the default's
# learner (docs/peg-evaluation.md "Beyond the paper: all four quadrants").
extends: ../../tasks/peg-omni.yaml
name: peg-omni-pipeline
dqn:
  actors: 4                         # assumption: tasks/peg.yaml's learner
  pipeline: true
  gamma: 0.995
termination:
  max_steps: 200                    # assumption: tasks/peg.yaml's 4 s
