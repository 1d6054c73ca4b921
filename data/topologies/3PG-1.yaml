name: 3PG-1
gears:
- name: PG1
  ring_to_sun: 2
- name: PG2
  ring_to_sun: 2
- name: PG3
  ring_to_sun: 2
shafts: []
components:
  output: PG3.C
  engine: PG1.R
  mg1: PG1.S
  mg2: PG2.S
links:
- - PG1.C
  - PG2.C
- - PG1.R
  - PG3.R
clutches:
  CL1:
  - PG1.C
  - PG3.S
  CL2:
  - PG3.S
  - ground
  CL3:
  - PG2.R
  - PG3.C
final_drive: 3.95
