name: ch4-corridor-1000
description: "Ch. 4 scalability: 1,000 agents squeeze through a 30 m corridor in a 160x160 field to [130, 130]"
seed: 0
arena: {width: 160, height: 160, walls: true}
obstacles:
  - rectangle: {min: [70, 0], max: [90, 62]}
  - rectangle: {min: [70, 98], max: [90, 160]}
  - circle: {center: [45, 75], radius: 4}
  - circle: {center: [115, 95], radius: 4}
targets:
  - [130, 130]
goal_tolerance: 25.0
swarm:
  count: 1000
  start:
    disc: {center: [30, 30], radius: 12}
  body_radius: 0.2
  repulsion_radius: 0.5
  dynamics: single_integrator
  max_speed: 1.0
sensors:
  count: 8
  spacing_deg: 45
  range_min: 0.5
  range_max: 5.0
controller:
  kind: ellipse
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 600
