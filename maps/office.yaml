# An office floor of 10 m x 8 m: an outer wall with a recess, two pillars, and
# interior partitions with doorways (two-sided walls). 38 facets.
name: office
units: m
free_space:
  - exterior: [[0, 0], [10, 0], [10, 8], [6.5, 8], [6.5, 7.2], [5.5, 7.2], [5.5, 8], [0, 8]]
    holes:
      - [[4.6, 3.6], [5.0, 3.6], [5.0, 4.0], [4.6, 4.0]]
      - [[7.6, 3.6], [8.0, 3.6], [8.0, 4.0], [7.6, 4.0]]
walls:
  - [[0, 5], [1.8, 5]]          # north offices' south wall, doorways between
  - [[2.8, 5], [4.6, 5]]
  - [[5.8, 5], [8.2, 5]]
  - [[9.2, 5], [10, 5]]
  - [[3.4, 5], [3.4, 8]]        # partition between north offices
  - [[0, 2.6], [2.0, 2.6]]      # south-west office
  - [[3.0, 2.6], [3.4, 2.6]]
  - [[3.4, 0], [3.4, 2.6]]
  - [[7.0, 0], [7.0, 1.4]]      # south-east storeroom, door above
  - [[7.0, 2.2], [7.0, 2.6]]
  - [[7.0, 2.6], [10, 2.6]]
