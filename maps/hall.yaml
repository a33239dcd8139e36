# An open hall described by five facets only, after the real-data example of
# Meizel et al. (2002), Fig. 11: steps, doors and furniture are not mapped,
# so many readings are outliers. The north-east corner is cut and there is an
# opening in the north wall.
name: hall
units: m
facets:
  - [0.0, 0.0, 4.9, 0.0]     # south wall, seen from the north
  - [4.9, 0.0, 4.9, 3.2]     # east wall
  - [4.9, 3.2, 2.8, 5.6]     # cut north-east corner
  - [2.0, 5.3, 0.0, 4.6]     # north wall, west of the opening
  - [0.0, 4.6, 0.0, 0.0]     # west wall
