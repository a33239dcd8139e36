# A 12 m × 8 m room with a pillar and eight point landmarks (reflectors or
# barcodes on the walls, corners and the pillar) for `localize bearings`.
name: landmarks-room
units: m
free_space:
  - exterior: [[0, 0], [12, 0], [12, 8], [0, 8]]
    holes: [[[5.5, 3.5], [6.5, 3.5], [6.5, 4.5], [5.5, 4.5]]]   # the pillar
landmarks:
  - {id: L1, x: 0.2, y: 0.2}     # south-west corner
  - {id: L2, x: 6.0, y: 0.1}     # middle of the south wall
  - {id: L3, x: 11.8, y: 0.2}    # south-east corner
  - {id: L4, x: 11.9, y: 4.0}    # middle of the east wall
  - {id: L5, x: 11.8, y: 7.8}    # north-east corner
  - {id: L6, x: 6.0, y: 7.9}     # middle of the north wall
  - {id: L7, x: 0.2, y: 7.8}     # north-west corner
  - {id: L8, x: 0.1, y: 4.0}     # middle of the west wall
