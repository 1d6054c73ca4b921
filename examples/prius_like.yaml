# A Prius-like power-split layout: one planetary gear, engine on the carrier,
# MG1 on the sun, MG2 and the output on the ring; a brake on the carrier
# (engine) allows two-motor EV driving.  Schema: docs/modes.md.
name: prius-like
gears:
  - {name: PG1, ring_to_sun: 2.6}
shafts: []
components: {engine: PG1.C, mg1: PG1.S, mg2: PG1.R, output: PG1.R}
links: []
clutches:
  B1: [PG1.C, ground]       # engine brake
final_drive: 3.95
