name: ch4-six
description: "Ch. 4 Table 4.1 / Fig. 4.9: 6 agents from a circle at [5, 5] (r 2.5) through a maze-like 40x40 field to [35, 35]"
seed: 0
arena: {width: 40, height: 40, walls: true}
obstacles:
  - rectangle: {min: [0, 12], max: [21, 14]}
  - rectangle: {min: [25, 12], max: [40, 14]}
  - rectangle: {min: [0, 24], max: [23, 26]}
  - rectangle: {min: [30, 24], max: [40, 26]}
  - circle: {center: [30, 19], radius: 1.5}
  - polygon: [[20, 30], [24, 31], [22, 34]]
targets:
  - [35, 35]
goal_tolerance: 3.0
swarm:
  count: 6
  start:
    disc: {center: [5, 5], radius: 2.5}
  body_radius: 0.15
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
  params: {formation: {name: triangular, spacing: 1.5}, initial_radius: 2.5}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
