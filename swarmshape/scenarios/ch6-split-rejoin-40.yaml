name: ch6-split-rejoin-40
description: "Ch. 6 Fig. 6.9: 40x40, an island splits the way into two 6 m lanes that merge before one target, 100 agents, r^s 0.5"
seed: 0
arena: {width: 40, height: 40, walls: true}
obstacles:
  - rectangle: {min: [16, 12], max: [24, 26]}
  - rectangle: {min: [0, 12], max: [10, 26]}
  - rectangle: {min: [30, 12], max: [40, 26]}
targets:
  - [20, 34]
goal_tolerance: 7.0  # the 100-agent region is 6.1 m in radius
swarm:
  count: 100
  start:
    disc: {center: [20, 5], radius: 4}
  body_radius: 0.15
  repulsion_radius: 0.5
  dynamics: single_integrator
  max_speed: 1.0
sensors:
  count: 8
  spacing_deg: 45
  range_min: 2.0
  range_max: 5.0
controller:
  kind: split_merge
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
