name: 2PG-1
description: "Thesis 2PG-1 reconstructed (Fig. 3.2 unavailable) by tools/reconstruct_thesis_topologies.py, see docs/thesis_topologies.md: engine PG1.C, mg1 PG1.S, mg2 PG2.S, output PG2.R; links PG1.R-PG2.C; CL1 joins MG1 (PG1.S) to output (PG2.R); CL2 brake on engine (PG1.C); CL3 brake on PG1.R=PG2.C; 4/4 Table 3.2 rows met"
gears:
  - {name: PG1, ring_to_sun: 2.6}
  - {name: PG2, ring_to_sun: 2.63}
shafts: []
components: {engine: PG1.C, mg1: PG1.S, mg2: PG2.S, output: PG2.R}
links:
  - [PG1.R, PG2.C]
clutches:
  CL1: [PG1.S, PG2.R]       # joins MG1 (PG1.S) to output (PG2.R)
  CL2: [PG1.C, ground]      # brake on engine (PG1.C)
  CL3: [PG1.R, ground]      # brake on PG1.R=PG2.C
final_drive: 3.95
