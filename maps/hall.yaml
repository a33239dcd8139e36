# An open hall described by five facets only, after the real-data example of
# Meizel et al. (2002), Fig. 11: steps, doors and furniture are not mapped,
# so many readings are outliers.
name: hall
units: m
facets:
  - [0.0, 0.0, 4.5, 0.0]     # south wall, seen from the north
  - [4.5, 0.0, 4.5, 5.5]     # east wall
  - [4.5, 5.5, 1.5, 5.5]     # north wall (its west end is an opening)
  - [0.8, 5.5, 0.0, 5.5]     # north wall, west of the opening
  - [0.0, 5.5, 0.0, 0.0]     # west wall
