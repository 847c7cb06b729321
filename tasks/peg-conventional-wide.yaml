# The conventional baseline (the paper's comparison: DQN position commands under one fixed diagonal
# stiffness) on the default task, tasks/peg.yaml: hole errors uniform ±3.5 mm, tilt 0–2°, the same
# start, state, reward, limits and training budget, so its grids sit beside the learned policy's
# (docs/peg-evaluation.md). tasks/peg-conventional.yaml is the same baseline on the pre-issue-15
# default, where the README's older results were measured.
extends: peg.yaml
name: peg-conventional-wide
description: Conventional method on the default task — DQN position commands under fixed K4, hole errors ±3.5 mm, tilt 0-2°.
method: position                    # the agent's action moves the reference (not the paper's method: its baseline)
position:
  stiffness: K4                     # assumption: the one fixed diagonal stiffness, the paper's insertion matrix diag(300, 300, 800)
  step_mm: 0.2                      # assumption: 0.2 mm per 20 ms (10 mm/s), the value measured for tasks/peg-conventional.yaml, the descent speed here
  directions:                       # assumption: the mirror of K1–K4 — the same prior knowledge of the quadrant the hole lies in
    "+x-y": [1.0, -1.0]             # like K1: toward +x and -y
    "+x": [1.0, 0.0]                # like K2
    "-y": [0.0, -1.0]               # like K3
    hold: [0.0, 0.0]                # like K4: stop moving laterally (the descent goes on)
oracle:
  roles:                            # the privileged oracle on these actions (the same switching rule as on K1–K4)
    both_off: "+x-y"
    y_aligned: "+x"
    x_aligned: "-y"
    captured: hold

dqn:
  bootstrap: null                   # one network, as where this file's results were measured (tasks/peg.yaml learns five bootstrapped heads since session 20)
  temporal_exploration: null        # ε-greedy, as where this file's results were measured (tasks/peg.yaml holds its random actions since session 20)
  average_tau: null                 # the online network is the greedy policy, as where this file's results were measured (tasks/peg.yaml averages since session 15)
  actors: 1                         # assumption: the classic loop, where this baseline was measured (peg.yaml learns from pipelined rounds of 4 since session 10)
  pipeline: false
  gamma: 0.99                       # assumption: the discount where this task's results were measured (tasks/peg.yaml uses 0.995 since session 10)

deploy:
  safe_action: hold                 # assumption: the watchdog holds the reference (actions here are moves, not matrices)
initial:
  tilt_upright_probability: null    # the tilt range alone, as where this file's results were measured (tasks/peg.yaml holds 30 % of its episodes upright since session 20)
termination:
  max_steps: 200                    # assumption: 4 s, where this file's results were measured (tasks/peg.yaml: 6 s since session 20)
