# Facets traced from the ROS map {tmp}/room.yaml (60x40 cells of 0.05 m, origin [-0.5, -0.25, 0]).
# Each facet reflects on the left of A->B, towards free (or unknown) cells.
# 15 facets from 3 occupied regions (244 cells); tolerance 0.05 m.
# Distance from the cell boundary to the traced facets: max 0.0522 m, RMS 0.0153 m.
name: room
units: m
facets:
- [-0.5, -0.225, -0.475, 1.75]
- [-0.475, 1.75, 2.5, 1.725]
- [2.5, 1.725, 2.475, -0.25]
- [2.475, -0.25, -0.5, -0.225]
- [-0.425, -0.2, 2.425, -0.2]
- [2.425, -0.2, 2.45, 1.675]
- [2.45, 1.675, -0.425, 1.7]
- [-0.425, 1.7, -0.425, -0.2]
- [1.25, 0.475, 1.275, 0.5]
- [1.275, 0.5, 1.85, -0.075]
- [1.85, -0.075, 1.25, 0.475]
- [0.5, 0.725, 0.525, 1.0]
- [0.525, 1.0, 0.8, 0.975]
- [0.8, 0.975, 0.775, 0.7]
- [0.775, 0.7, 0.5, 0.725]
