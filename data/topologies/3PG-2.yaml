name: 3PG-2
gears:
- name: PG1
  ring_to_sun: 2
- name: PG2
  ring_to_sun: 2
- name: PG3
  ring_to_sun: 2
shafts: []
components:
  output: PG1.C
  engine: PG1.R
  mg1: PG1.S
  mg2: PG2.S
links:
- - PG1.C
  - PG2.C
- - PG1.R
  - PG3.C
clutches:
  CL1:
  - PG2.R
  - ground
  CL2:
  - PG1.S
  - PG2.R
  CL3:
  - PG2.S
  - PG3.R
  CL4:
  - PG3.S
  - ground
final_drive: 3.95
