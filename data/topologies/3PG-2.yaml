name: 3PG-2
description: "Thesis 3PG-2 reconstructed (Fig. 3.2 unavailable) by tools/reconstruct_thesis_topologies.py, see docs/thesis_topologies.md: engine PG1.R, mg1 PG1.S, mg2 PG2.S, output PG1.C; links PG1.C-PG2.C, PG1.R-PG3.R; CL1 brake on PG2.R; CL2 joins MG1 (PG1.S) to PG2.R; CL3 joins output (PG1.C=PG2.C) to PG3.C; CL4 joins MG2 (PG2.S) to PG3.S; 4/7 Table 3.2 rows met"
gears:
  - {name: PG1, ring_to_sun: 2}
  - {name: PG2, ring_to_sun: 2}
  - {name: PG3, ring_to_sun: 2}
shafts: []
components: {engine: PG1.R, mg1: PG1.S, mg2: PG2.S, output: PG1.C}
links:
  - [PG1.C, PG2.C]
  - [PG1.R, PG3.R]
clutches:
  CL1: [PG2.R, ground]      # brake on PG2.R
  CL2: [PG1.S, PG2.R]       # joins MG1 (PG1.S) to PG2.R
  CL3: [PG1.C, PG3.C]       # joins output (PG1.C=PG2.C) to PG3.C
  CL4: [PG2.S, PG3.S]       # joins MG2 (PG2.S) to PG3.S
final_drive: 3.95
