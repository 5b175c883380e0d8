# The swarm passes every moving obstacle before it forms at the goal (Fig. 7.6): the goal's
# tolerance disc (x 255-345) lies clear of the last obstacle's swept band (x 225-245).
arena:
  width: 340
  height: 150
  walls: true
controller:
  kind: apf
  params:
    tuner: bat
description: 'Ch. 7 case 4 (Fig. 7.6, Table 7.3 high): 4 SonPI robots, narrow pathways
  and three moving obstacles, 340x150 cm'
goal_tolerance: 45
name: ch7-case4-complex
obstacles:
- rectangle:
    min:
    - 90
    - 0
    max:
    - 105
    - 45
- rectangle:
    min:
    - 90
    - 105
    max:
    - 105
    - 150
- rectangle:
    min:
    - 190
    - 0
    max:
    - 205
    - 40
- rectangle:
    min:
    - 190
    - 110
    max:
    - 205
    - 150
- moving:
    circle:
      center:
      - 145
      - 35
      radius: 10
    waypoints:
    - - 145
      - 35
    - - 145
      - 115
    speed: 6
    loop: true
- moving:
    circle:
      center:
      - 235
      - 115
      radius: 10
    waypoints:
    - - 235
      - 115
    - - 235
      - 35
    speed: 6
    loop: true
- moving:
    circle:
      center:
      - 60
      - 130
      radius: 8
    waypoints:
    - - 60
      - 130
    - - 60
      - 100
    speed: 4
    loop: true
run:
  dt: 0.05
  max_time: 400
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
- - 300
  - 75
units: cm
