name: ch7-arena-390x170
description: "Ch. 7 Fig. 7.13: 390x170 cm arena with static obstacles and multiple tracks, 6 SonPI robots (5 sonars 45 deg apart, differential drive)"
seed: 0
units: cm
arena: {width: 390, height: 170, walls: true}
obstacles:
  - rectangle: {min: [110, 55], max: [250, 70]}
  - rectangle: {min: [110, 110], max: [250, 125]}
  - rectangle: {min: [70, 0], max: [85, 30]}
  - rectangle: {min: [290, 140], max: [305, 170]}
  - circle: {center: [320, 60], radius: 15}
targets:
  # the goal keeps the gathered swarm (radius ~34 cm) clear of the walls
  - [345, 115]
goal_tolerance: 35
swarm:
  count: 6
  start:
    disc: {center: [40, 90], radius: 35}
  # a robot about 10 cm across: the thesis's repulsion range of 11.3 cm (Sec. 7.4.2) packs it
  body_radius: 5
  repulsion_radius: 11.3
  dynamics: unicycle
  max_speed: 20
  max_accel: 40
  wheel_base: 9
  max_turn_rate: 3.0
sensors:
  count: 5
  spacing_deg: 45
  range_min: 5
  range_max: 150
controller:
  kind: apf
  params: {}
run:
  dt: 0.05
  replan_period: 0.25
  max_time: 400
