# benchmarks/peg/temporal-bootstrap-upright.yaml with 6 s episodes (300 agent steps) instead of 4 s
# (200). The paper's episodes last up to K = 500 steps (10 s); this cell's default ends them at 4 s so
# a stalling policy pays inside the discount horizon (DESIGN §3, sixth round), and 3 s → 4 s gained
# every seed grid cells (session 9). The grid's remaining misses are timeouts in the far corner
# (the true hole 7–8.5 mm from the start); a 4 s policy run for 5 or 8 s gained little (session 13):
# it had not learnt to use the time. Measured in docs/peg-evaluation.md ("Session 20").
extends: temporal-bootstrap-upright.yaml
name: peg-temporal-bootstrap-upright-6s
termination:
  max_steps: 300                    # assumption: 6 s, between the default's 4 s and the paper's K = 500 steps (10 s); the step cost and γ 0.995 keep a stall costly
