# Fig. 18, 20, 22: vision system, off-policy Monte Carlo: conventional (Alg. 6) vs
# TOE (Alg. 7) vs EOE.  The thesis shows "a sampling" of one setting; epsilon (the
# behaviour policy's Eq. 35) is the one parameter the three share, so the grid is
# epsilon in {0.1} (add values to get more panels).  MC's gamma stays at its default 1.
name: thesis-vision-mc
description: "Fig. 18, 20, 22 (vision tracker, synthetic rig, faster than real time): MC vs TOE vs EOE, 10 seeds."
kind: tracker
scenario: ../metronome.yaml      # the synthetic rig (metronome disc), emulated servo
duration: 600              # seconds of tracking, simulated faster than real time
seeds: 10
grid:
  epsilon: [0.1]
methods:
  mc: {}
  toe: {}
  eoe: {}
  # Baselines (issue 13): does anything learn?  Each is drawn in every panel, compared
  # seed by seed with every method over the last half of the episodes.
  random: {axes: []}         # uniform over A(s): the floor every method must beat
  q_learning: {axes: []}     # the textbook TD control (Sutton & Barto §6.5), its defaults
figures: [18, 20, 22]
