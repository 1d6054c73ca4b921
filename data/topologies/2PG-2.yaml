name: 2PG-2
description: "Thesis 2PG-2 reconstructed (Fig. 3.2 unavailable) by tools/reconstruct_thesis_topologies.py, see docs/thesis_topologies.md: engine PG1.R, mg1 PG1.S, mg2 PG2.S, output PG2.C; links PG1.R-PG2.R; CL1 joins PG1.C to output (PG2.C); CL2 brake on MG1 (PG1.S); CL3 brake on engine (PG1.R=PG2.R); 4/5 Table 3.2 rows met"
gears:
  - {name: PG1, ring_to_sun: 2.6}
  - {name: PG2, ring_to_sun: 2.63}
shafts: []
components: {engine: PG1.R, mg1: PG1.S, mg2: PG2.S, output: PG2.C}
links:
  - [PG1.R, PG2.R]
clutches:
  CL1: [PG1.C, PG2.C]       # joins PG1.C to output (PG2.C)
  CL2: [PG1.S, ground]      # brake on MG1 (PG1.S)
  CL3: [PG1.R, ground]      # brake on engine (PG1.R=PG2.R)
final_drive: 3.95
