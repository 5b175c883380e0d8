arena:
  width: 250
  height: 150
  walls: true
controller:
  kind: apf
  params:
    tuner: bat
description: 'Ch. 7 case 2 (Figs. 7.3-7.4, Table 7.2): 3 SonPI robots (4 with --agents
  4) through a 50 cm opening in a wall, 250x150 cm'
goal_tolerance: 45
name: ch7-case2-static
obstacles:
- rectangle:
    min:
    - 120
    - 0
    max:
    - 135
    - 50
- rectangle:
    min:
    - 120
    - 100
    max:
    - 135
    - 150
- circle:
    center:
    - 175
    - 40
    radius: 12
run:
  dt: 0.05
  max_time: 300
  replan_period: 0.25
seed: 0
sensors:
  count: 5
  range_max: 150
  range_min: 5
  spacing_deg: 45
swarm:
  body_radius: 8
  count: 3
  dynamics: unicycle
  max_accel: 40
  max_speed: 20
  max_turn_rate: 3.0
  repulsion_radius: 20
  start:
    disc:
      center:
      - 50
      - 75
      radius: 30
  wheel_base: 12
targets:
- - 205
  - 75
units: cm
