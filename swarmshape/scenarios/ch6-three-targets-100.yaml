name: ch6-three-targets-100
description: "Ch. 6 Fig. 6.7: 100x100, three lanes to three targets, 50 agents, r^s 3.2"
seed: 0
arena: {width: 100, height: 100, walls: true}
obstacles:
  - polygon: [[37, 45], [43, 45], [37, 95], [25, 95]]
  - polygon: [[57, 45], [63, 45], [75, 95], [63, 95]]
  - rectangle: {min: [0, 45], max: [8, 60]}
  - rectangle: {min: [92, 45], max: [100, 60]}
targets:
  - [14, 88]
  - [50, 88]
  - [86, 88]
goal_tolerance: 10.0  # a sub-swarm region is about 8 m in radius
swarm:
  count: 50
  start:
    disc: {center: [50, 20], radius: 16}
  body_radius: 0.5
  repulsion_radius: 1.6  # the thesis's r^s = 3.2 is the spacing (Fig. 6.8: area ~ 500 for 50 agents); see docs/interpretation.md
  dynamics: single_integrator
  max_speed: 2.0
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
