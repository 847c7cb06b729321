# The conventional method (see peg-conventional.yaml) on the tilted training task peg-tilt.yaml
# (2° initial tilt, soft rotational admittance): position commands under fixed K4.
extends: peg-tilt.yaml
name: peg-conventional-tilt
description: Conventional method — DQN position commands under fixed K4, 2° initial tilt.
method: position                    # the agent's action moves the reference (the paper's baseline)
position:                           # as in peg-conventional.yaml
  stiffness: K4                     # assumption: the one fixed diagonal stiffness
  step_mm: 0.2                      # assumption: as peg-conventional.yaml
  directions:                       # assumption: the mirror of K1–K4
    "+x-y": [1.0, -1.0]
    "+x": [1.0, 0.0]
    "-y": [0.0, -1.0]
    hold: [0.0, 0.0]
oracle:
  roles: {both_off: "+x-y", y_aligned: "+x", x_aligned: "-y", captured: hold}

deploy:
  safe_action: hold                 # assumption: the watchdog holds the reference (actions here are moves, not matrices)
