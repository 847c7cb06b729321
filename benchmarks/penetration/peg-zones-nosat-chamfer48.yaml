# benchmarks/penetration/peg-zones-nosat.yaml with a 48-gon chamfer hull (issue 16 part 2)
extends: peg-zones-nosat.yaml
name: peg-zones-nosat-chamfer48
geometry:
  peg_chamfer_vertices: 48          # assumption under test (default 96)
