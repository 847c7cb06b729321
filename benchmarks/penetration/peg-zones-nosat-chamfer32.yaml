# benchmarks/penetration/peg-zones-nosat.yaml with a 32-gon chamfer hull (issue 16 part 2)
extends: peg-zones-nosat.yaml
name: peg-zones-nosat-chamfer32
geometry:
  peg_chamfer_vertices: 32          # assumption under test (default 96)
