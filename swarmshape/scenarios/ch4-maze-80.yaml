name: ch4-maze-80
description: "Ch. 4 Fig. 4.10: 80x80, a chain of obstacles funnelling into a 6 m x 10 m corridor, 50 agents to [70, 70]"
seed: 0
arena: {width: 80, height: 80, walls: true}
obstacles:
  - circle: {center: [22, 30], radius: 3}
  - circle: {center: [30, 22], radius: 2.5}
  - circle: {center: [14, 30], radius: 2}
  - circle: {center: [30, 12], radius: 2}
  - rectangle: {min: [36, 0], max: [46, 36]}
  - rectangle: {min: [36, 42], max: [46, 80]}
  - circle: {center: [58, 46], radius: 3}
  - rectangle: {min: [60, 58], max: [66, 62]}
targets:
  - [70, 70]
goal_tolerance: 5.0
swarm:
  count: 50
  start:
    disc: {center: [10, 10], radius: 6}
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
  max_time: 400
