# The same room with both corridors 0.8 m wide, placed so that the map is
# symmetric under a half turn about (2, 1.25), after Meizel et al. (2002),
# Fig. 7: a scan fits two poses, so two hypotheses are the right answer.
name: two-corridors-equal
units: m
free_space:
  - exterior: [[0, 0.5], [2.6, 0.5], [2.6, 0], [3.4, 0], [3.4, 0.5], [4, 0.5],
               [4, 2], [1.4, 2], [1.4, 2.5], [0.6, 2.5], [0.6, 2], [0, 2]]
