name: ch5-irregular-50
description: "Ch. 5 Table 5.1 / Fig. 5.8: 14 agents, 50x50, regular and irregular obstacles with narrow corridors, to [35, 35]"
seed: 0
arena: {width: 50, height: 50, walls: true}
obstacles:
  - polygon: [[14, 4], [21, 7], [19, 16], [13, 14]]
  - polygon: [[25, 8], [33, 7], [34, 16], [27, 17]]
  - rectangle: {min: [4, 20], max: [16, 24]}
  - polygon: [[16, 28], [22, 27], [21, 33], [16, 32]]
  - circle: {center: [41, 24], radius: 2.5}
  - polygon: [[10, 30], [16, 31], [15, 38], [9, 36]]
  - rectangle: {min: [27, 43], max: [41, 46]}
targets:
  - [35, 35]
goal_tolerance: 5.0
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
  kind: polygon
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
