# The conventional method the paper compares with (Sec. I–II, Inoue et al. 2017): the same DQN, the same
# state, reward and cell as tasks/peg.yaml, but every 20 ms the agent moves the position reference
# instead of choosing a stiffness; the admittance model runs one fixed diagonal stiffness throughout.
extends: peg-paper-kr50.yaml   # the pre-issue-15 default, where its README results were measured (not re-trained on the new peg.yaml)
name: peg-conventional
description: Conventional method — DQN position commands (lateral reference increments) under fixed K4.
method: position                    # the agent's action moves the reference (not the paper's method: its baseline)
position:
  stiffness: K4                     # assumption: the one fixed diagonal stiffness, the paper's insertion matrix diag(300, 300, 800)
  step_mm: 0.2                      # assumption: 0.2 mm per 20 ms (10 mm/s). The oracle on these actions, 4 episodes each: 0.05 mm 3/4 (2.32 s); 0.1 mm 4/4, 2.00 s, 3.3 N peak; 0.2 mm 4/4, 2.00 s, 1.6 N — the largest tried that stays at the descent-bound time, with the least force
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

deploy:
  safe_action: hold                 # assumption: the watchdog holds the reference (actions here are moves, not matrices)
