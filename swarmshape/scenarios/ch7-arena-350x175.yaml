name: ch7-arena-350x175
description: "Ch. 7 Fig. 7.8: 350x175 cm arena, 3 static obstacles and 2 moving cars, 3 SonPI robots (5 sonars 45 deg apart, differential drive)"
seed: 0
units: cm
arena: {width: 350, height: 175, walls: true}
obstacles:
  - rectangle: {min: [90, 0], max: [110, 60]}
  - rectangle: {min: [160, 115], max: [180, 175]}
  - circle: {center: [262, 70], radius: 18}  # 19 cm clear of the second car's path (x <= 225): a robot fits
  - moving:
      rectangle: {min: [125, 80], max: [145, 95]}
      waypoints: [[135, 60], [135, 130]]
      speed: 8
      loop: true
  - moving:
      rectangle: {min: [205, 40], max: [225, 55]}
      waypoints: [[215, 30], [215, 140]]
      speed: 10
      loop: true
targets:
  - [320, 120]
goal_tolerance: 30
swarm:
  count: 3
  start:
    disc: {center: [35, 60], radius: 28}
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
  max_time: 300
