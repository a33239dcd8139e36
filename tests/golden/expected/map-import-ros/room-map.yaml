# Facets traced from the ROS map {tmp}/room.yaml (60x40 cells of 0.05 m, origin [-0.5, -0.25, 0]).
# Each facet reflects on the left of A->B, towards free (or unknown) cells.
# 15 facets from 3 occupied regions (244 cells); tolerance 0.05 m.
# Distance from the cell boundary to the traced facets: max 0.0354 m, RMS 0.0057 m.
name: room
units: m
facets:
- [-0.5, -0.25, -0.5, 1.75]
- [-0.5, 1.75, 2.5, 1.75]
- [2.5, 1.75, 2.5, -0.25]
- [2.5, -0.25, -0.5, -0.25]
- [-0.45, -0.2, 2.45, -0.2]
- [2.45, -0.2, 2.45, 1.7]
- [2.45, 1.7, -0.45, 1.7]
- [-0.45, 1.7, -0.45, -0.2]
- [1.25, 0.45, 1.25, 0.5]
- [1.25, 0.5, 1.85, -0.1]
- [1.85, -0.1, 1.25, 0.45]
- [0.5, 0.7, 0.5, 1.0]
- [0.5, 1.0, 0.8, 1.0]
- [0.8, 1.0, 0.8, 0.7]
- [0.8, 0.7, 0.5, 0.7]
