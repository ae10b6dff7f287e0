# Every Table 4 state: a storm scenario tuned so that, in 600 s at the default seed,
# swarms visit each of the 17 swarm states 0-16 (and lone bots state 17), so that every
# row of Tables 6 and 7 is exercised.  Built from storm.yaml; what differs (all values the
# thesis does not give, see docs/scenarios.md) is marked "every state".
#   ecosim run scenarios/every-state.yaml      (the summary prints the state occupancy)
name: every-state
description: Storm scenario in which every Table 4 state (0-16) occurs within 600 s.
seed: 1
duration: 600            # simulated seconds (about 200 episodes)
decision_step: 0.2

episode: {min: 2.0, max: 4.0, step: 0.2}     # §7: [2 s, 4 s] in 200 ms increments

world:
  width: 1000
  height: 1000
  inspection_interval: 40   # every state (storm: 60): more towers due, swarms travel the wires
  tower_detect_range: 10    # every state (default 25): state 11 is a mounted swarm past this
  lines:
    - name: north
      towers:
        - {x: 100, y: 350, height: 30}
        - {x: 250, y: 350, height: 30}
        - {x: 400, y: 350, height: 35}
        - {x: 550, y: 350, height: 35}
        - {x: 700, y: 350, height: 30}
        - {x: 850, y: 350, height: 30}
    - name: south
      towers:
        - {x: 100, y: 650, height: 30}
        - {x: 250, y: 650, height: 30}
        - {x: 400, y: 650, height: 35}
        - {x: 550, y: 650, height: 35}
        - {x: 700, y: 650, height: 30}
        - {x: 850, y: 650, height: 30}

sunlight: {day_length: 120, start_phase: 0.3, cloud_mean: 0.3, weak_threshold: 0.35}   # every state: cloud 0.3 (storm 0.6): plenty of sun with low energy (1, 5, 7, 9)
wind: {mean: 4, gust_rate: 0.5, gust_strength: 9, high_threshold: 14}   # every state (storm: mean 6, gusts 0.3): storms no longer always blow a gale, so swarms can mount in them (6, 7, 15)
storms: {rate: 0.05, duration: 40, intensity: 7}       # every state (storm: 0.025, 30 s): storms about 2/3 of the time
lightning: {strike_rate: 3.0, danger_radius: 100, warning_time: 3.0, damage: 0.3, kill_chance: 0.1}   # every state (storm: 1.0, 60 m, 2 s)
emf: {fault_rate: 0.02, duration: 30, detect_range: 40}

adversaries:
  - {kind: fox, count: 8, speed: 3.0, sensor_range: 90, attack_drain: 0.05, kill_chance: 0.02}   # every state (storm: 6): adversaries for 4, 5, 14

bots:
  count: 60               # every state (storm: 40): more swarms, more rare visits
  initial_charge: 0.8
  low_charge_threshold: 0.45  # every state (storm: 0.3): more low energy (0-9), also on wires
  sensor_range: 30
  speed: {ground: 1.5, tower: 30.0, wire: 8.0}  # every state (storm: 3, 1): fast climbs and wires, so a swarm's few
                                                #   steps on a wire reach mid-span (11) and storms (6-9)
  solar_recharge: 0.04
  dormant_removal: 90    # longer than a night (day_length 120: ~60 s of dark)
  swarm: {min_size: 2, max_size: 8}
  spawn_area: near_lines
  arrival_rate: 0.05     # a replacement bot every 20 s on average: the fleet is kept up

controller:
  method: irc
  params: {beta: 0.1, alpha: 0.1}

output:
  dir: runs
  trajectory_interval: 1.0
