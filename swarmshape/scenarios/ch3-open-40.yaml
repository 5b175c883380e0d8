name: ch3-open-40
description: "Ch. 3 (Figs. 3.11-3.14): 40x40 open field, static blocks and walls, one moving obstacle, 6 agents to [35, 35]"
seed: 0
arena: {width: 40, height: 40, walls: true}
obstacles:
  - rectangle: {min: [11, 3], max: [14, 10]}
  - polygon: [[17, 16], [22, 14], [24, 19], [19, 22]]
  - rectangle: {min: [28, 8], max: [31, 20]}
  - circle: {center: [10, 24], radius: 2.5}
  - rectangle: {min: [20, 30], max: [24, 33]}
  - moving:
      circle: {center: [25, 22], radius: 1.5}
      waypoints: [[25, 22], [33, 30]]
      speed: 0.4
      loop: true
targets:
  - [35, 35]
goal_tolerance: 3.0
swarm:
  count: 6
  start:
    disc: {center: [5, 5], radius: 3}
  body_radius: 0.25
  repulsion_radius: 1.0
  dynamics: double_integrator
  max_speed: 1.0
  max_accel: 2.0
sensors:
  count: 8
  spacing_deg: 45
  range_min: 0.5
  range_max: 5.0
controller:
  kind: apf
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
