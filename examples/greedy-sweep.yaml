# Your own controller against IRC on the calm scenario (docs/controllers.md).
name: greedy-vs-irc
scenario: ../scenarios/calm.yaml
duration: 60
seeds: 3
methods:
  "greedy_controller:Greedy": {label: GREEDY, params: {epsilon: 0.05}}
  irc: {}
