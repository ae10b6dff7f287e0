# Fig. 13: ecosystem testbed, normalised average reward, IRC vs RCRC.
# Panels (a)-(f): beta in {0.1, 0.5, 0.9} x alpha in {0.1, 0.9}.  alpha is IRC's step size
# for the reference reward (Alg. 2); RCRC's reference reward is rough coverage (Alg. 3,
# Eq. 26), so RCRC takes beta only: it runs once per beta and seed and is drawn in both
# alpha panels, compared seed by seed with IRC at that alpha.
name: thesis-rc
description: "Fig. 13 (ecosystem): IRC vs RCRC over beta x alpha, 10 seeds per cell."
kind: ecosystem
scenario: ../thesis.yaml
duration: 600              # about 200 episodes of 2-4 s
seeds: 10
grid:
  beta: [0.1, 0.5, 0.9]
  alpha: [0.1, 0.9]
methods:
  irc: {}
  rcrc: {axes: [beta]}
  # Baselines (issue 13): does anything learn?  Each is drawn in every panel, compared
  # seed by seed with every method over the last half of the episodes.
  random: {axes: []}         # uniform over A(s): the floor every method must beat
  q_learning: {axes: []}     # the textbook TD control (Sutton & Barto §6.5), its defaults
figures: [13]
