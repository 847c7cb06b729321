# benchmarks/peg/average.yaml (tasks/peg.yaml, the default learner, with every evaluated network kept)
# learnt as bootstrapped DQN (Osband et al. 2016): five Q-networks side by side, each training episode
# acted ε-greedily by one of them (drawn per episode), each transition in a head's loss with
# probability 0.5. The misses of the default's policies are long searches that must be held for ~2 s
# with no contact signal (the far corner e = (3, −3) needs K1 for 100 agent steps, the oracle's trace),
# which step-by-step ε dithering almost never explores; a head acts one consistent guess for a whole
# episode. The greedy policy is the heads' mean Q (like `stiffrl ensemble`, from one run).
# Measured in docs/peg-evaluation.md ("Session 18").
extends: average.yaml
name: peg-bootstrap
dqn:
  bootstrap:
    heads: 5                        # assumption: Osband et al. used 10; 5 costs ≈ 1.5× a gradient step here
    mask_probability: 0.5           # assumption: Osband et al.'s p = 0.5 (each head learns from half the transitions)
