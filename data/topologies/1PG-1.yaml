name: 1PG-1
description: "Thesis 1PG-1 reconstructed (Fig. 3.2 unavailable) by tools/reconstruct_thesis_topologies.py, see docs/thesis_topologies.md: engine PG1.C, mg1 PG1.S, mg2 OUT, output OUT; no permanent links; CL1 joins PG1.R to MG2+output (OUT); CL2 brake on engine (PG1.C); CL3 lock-up of PG1 (PG1.R-PG1.C); 4/4 Table 3.2 rows met"
gears:
  - {name: PG1, ring_to_sun: 2.6}
shafts: [OUT]
components: {engine: PG1.C, mg1: PG1.S, mg2: OUT, output: OUT}
links: []
clutches:
  CL1: [PG1.R, OUT]         # joins PG1.R to MG2+output (OUT)
  CL2: [PG1.C, ground]      # brake on engine (PG1.C)
  CL3: [PG1.R, PG1.C]       # lock-up of PG1 (PG1.R-PG1.C)
final_drive: 3.95
