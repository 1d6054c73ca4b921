name: 1PG-1
gears:
- name: PG1
  ring_to_sun: 2.6
shafts:
- OUT
components:
  output: OUT
  engine: PG1.C
  mg1: PG1.S
  mg2: OUT
links: []
clutches:
  CL1:
  - PG1.R
  - OUT
  CL2:
  - PG1.C
  - ground
  CL3:
  - PG1.R
  - PG1.C
final_drive: 3.95
