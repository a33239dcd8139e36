# A room with two dead-end corridors of different widths (0.6 m and 1.0 m),
# after the first example of Meizel et al. (2002), Fig. 5: one hypothesis.
name: two-corridors
units: m
free_space:
  - exterior: [[0, 0.5], [2.5, 0.5], [2.5, 0], [3.5, 0], [3.5, 0.5], [4, 0.5],
               [4, 2], [1.3, 2], [1.3, 2.5], [0.7, 2.5], [0.7, 2], [0, 2]]
