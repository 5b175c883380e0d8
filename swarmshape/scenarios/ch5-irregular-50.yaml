name: ch5-irregular-50
description: "Ch. 5 Table 5.1 / Fig. 5.8: 14 agents, 50x50, regular and irregular obstacles with narrow corridors, to [35, 35]"
seed: 0
arena: {width: 50, height: 50, walls: true}
obstacles:
  - polygon: [[14, 4], [21, 7], [19, 16], [13, 14]]
  - polygon: [[24, 11], [32, 9], [34, 19], [26, 21]]
  - rectangle: {min: [4, 20], max: [16, 24]}
  - polygon: [[20, 25], [27, 24], [26, 30], [21, 29]]
  - circle: {center: [38, 26], radius: 3}
  - polygon: [[10, 30], [16, 31], [15, 38], [9, 36]]
  - rectangle: {min: [28, 38], max: [42, 41]}
targets:
  - [35, 35]
goal_tolerance: 3.0
swarm:
  count: 14
  start:
    rectangle: {min: [3, 3], max: [11, 11]}
  body_radius: 0.25
  repulsion_radius: 1.0
  dynamics: single_integrator
  max_speed: 1.0
sensors:
  count: 8
  spacing_deg: 45
  range_min: 0.5
  range_max: 5.0
controller:
  kind: apf  # the Chapter 5 strategy `polygon` replaces this once it is registered
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
