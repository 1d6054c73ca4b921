name: 2PG-2
gears:
- name: PG1
  ring_to_sun: 2.6
- name: PG2
  ring_to_sun: 2.63
shafts: []
components:
  output: PG2.C
  engine: PG1.R
  mg1: PG1.S
  mg2: PG2.S
links:
- - PG1.R
  - PG2.R
clutches:
  CL1:
  - PG1.C
  - PG2.C
  CL2:
  - PG1.S
  - ground
  CL3:
  - PG1.R
  - ground
final_drive: 3.95
