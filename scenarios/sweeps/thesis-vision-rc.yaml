# Fig. 14: vision system, normalised average reward, IRC vs RCRC.
# Panels (a)-(f): beta in {0.1, 0.5, 0.9} x alpha in {0.1, 0.9}.  alpha is IRC's step size
# for the reference reward (Alg. 2); RCRC's reference reward is rough coverage (Alg. 3,
# Eq. 26), so RCRC takes beta only: it runs once per beta and seed and is drawn in both
# alpha panels, compared seed by seed with IRC at that alpha.
name: thesis-vision-rc
description: "Fig. 14 (vision tracker, synthetic rig, faster than real time): IRC vs RCRC over beta x alpha, 10 seeds per cell."
kind: tracker
scenario: ../metronome.yaml      # the synthetic rig (metronome disc), emulated servo
duration: 600              # seconds of tracking, simulated faster than real time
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
figures: [14]
