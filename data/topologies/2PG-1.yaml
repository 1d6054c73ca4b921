name: 2PG-1
gears:
- name: PG1
  ring_to_sun: 2.6
- name: PG2
  ring_to_sun: 2.63
shafts: []
components:
  output: PG2.R
  engine: PG1.C
  mg1: PG1.S
  mg2: PG2.S
links:
- - PG1.R
  - PG2.C
clutches:
  CL1:
  - PG1.S
  - PG2.R
  CL2:
  - PG1.C
  - ground
  CL3:
  - PG1.R
  - ground
final_drive: 3.95
