# The moving obstacle's lowest and highest points leave 20 cm to the blocks' corners (125, 30) and
# (125, 120): a 16 cm robot fits, so none is crushed there (docs/interpretation.md, "Crushers").
arena:
  width: 250
  height: 150
  walls: true
controller:
  kind: apf
  params:
    tuner: bat
description: 'Ch. 7 case 3 (Fig. 7.5, Table 7.3 low): 4 SonPI robots, static blocks
  and one moving obstacle crossing the way, 250x150 cm'
goal_tolerance: 45
name: ch7-case3-dynamic
obstacles:
- rectangle:
    min:
    - 110
    - 0
    max:
    - 125
    - 30
- rectangle:
    min:
    - 110
    - 120
    max:
    - 125
    - 150
- moving:
    circle:
      center:
      - 150
      - 50
      radius: 12
    waypoints:
    - - 150
      - 50
    - - 150
      - 100
    speed: 6
    loop: true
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
  count: 4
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
