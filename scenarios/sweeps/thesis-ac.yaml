# Fig. 15: ecosystem testbed, normalised average reward, AC vs ACRC.
# Panels (a)-(f): beta in {0.1, 0.5, 0.9} x gamma in {0.1, 1}; both methods take both
# (Alg. 4, Eq. 27-28; Alg. 5, Eq. 29).
name: thesis-ac
description: "Fig. 15 (ecosystem): AC vs ACRC over beta x gamma, 10 seeds per cell."
kind: ecosystem
scenario: ../thesis.yaml
duration: 600
seeds: 10
grid:
  beta: [0.1, 0.5, 0.9]
  gamma: [0.1, 1.0]
methods:
  ac: {}
  acrc: {}
  # Baselines (issue 13): does anything learn?  Each is drawn in every panel, compared
  # seed by seed with every method over the last half of the episodes.
  random: {axes: []}         # uniform over A(s): the floor every method must beat
  q_learning: {axes: []}     # the textbook TD control (Sutton & Barto §6.5), its defaults
figures: [15]
