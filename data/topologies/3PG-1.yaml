name: 3PG-1
description: "Thesis 3PG-1 reconstructed (Fig. 3.2 unavailable) by tools/reconstruct_thesis_topologies.py, see docs/thesis_topologies.md: engine PG1.R, mg1 PG1.S, mg2 PG2.S, output PG3.C; links PG1.C-PG3.R, PG1.R-PG2.C; CL1 joins PG2.R to output (PG3.C); CL2 joins MG2 (PG2.S) to output (PG3.C); CL3 brake on PG3.S; 4/7 Table 3.2 rows met"
gears:
  - {name: PG1, ring_to_sun: 2}
  - {name: PG2, ring_to_sun: 2}
  - {name: PG3, ring_to_sun: 2}
shafts: []
components: {engine: PG1.R, mg1: PG1.S, mg2: PG2.S, output: PG3.C}
links:
  - [PG1.C, PG3.R]
  - [PG1.R, PG2.C]
clutches:
  CL1: [PG2.R, PG3.C]       # joins PG2.R to output (PG3.C)
  CL2: [PG2.S, PG3.C]       # joins MG2 (PG2.S) to output (PG3.C)
  CL3: [PG3.S, ground]      # brake on PG3.S
final_drive: 3.95
