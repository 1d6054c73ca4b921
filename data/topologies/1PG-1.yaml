name: 1PG-1
gears:
  - {name: PG1, ring_to_sun: 2.6}
components: {engine: PG1.C, mg1: PG1.S, mg2: PG1.R, output: PG1.R}
clutches:
  B1: [PG1.C, ground]
final_drive: 3.95
