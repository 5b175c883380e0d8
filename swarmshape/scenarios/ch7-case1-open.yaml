name: ch7-case1-open
description: "Ch. 7 case 1 (Fig. 7.2, Table 7.1): 3 SonPI robots form a formation in an obstacle-less 200x120 cm arena"
seed: 0
units: cm
arena: {width: 200, height: 120, walls: true}
obstacles: []
targets:
  - [140, 60]
goal_tolerance: 25
swarm:
  count: 3
  start:
    disc: {center: [50, 60], radius: 25}
  body_radius: 8
  repulsion_radius: 20
  dynamics: unicycle
  max_speed: 20
  max_accel: 40
  wheel_base: 12
  max_turn_rate: 3.0
sensors:
  count: 5
  spacing_deg: 45
  range_min: 5
  range_max: 150
controller:
  kind: apf
  params: {tuner: bat}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 200
