# A 20 m × 12 m hall for a laser-navigation robot: six identical reflectors,
# four beacons of one colour and two barcoded landmarks (their own identities).
# A bearing may name an id (B1, B2) or a class (reflector, beacon): see the
# README's "Landmark classes".
name: reflector-hall
units: m
free_space:
  - exterior: [[0, 0], [20, 0], [20, 12], [0, 12]]
    holes: [[[9, 5], [11, 5], [11, 7], [9, 7]]]     # a column block
landmarks:
  - {id: R1, x: 0.1, y: 2.0, class: reflector}
  - {id: R2, x: 0.1, y: 9.5, class: reflector}
  - {id: R3, x: 6.0, y: 11.9, class: reflector}
  - {id: R4, x: 14.5, y: 11.9, class: reflector}
  - {id: R5, x: 19.9, y: 7.0, class: reflector}
  - {id: R6, x: 12.0, y: 0.1, class: reflector}
  - {id: C1, x: 9.0, y: 5.0, class: beacon}
  - {id: C2, x: 11.0, y: 7.0, class: beacon}
  - {id: C3, x: 19.9, y: 0.1, class: beacon}
  - {id: C4, x: 3.0, y: 0.1, class: beacon}
  - {id: B1, x: 17.0, y: 11.9}
  - {id: B2, x: 0.1, y: 6.0}
