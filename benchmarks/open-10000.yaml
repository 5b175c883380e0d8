name: open-10000
seed: 0
arena: {width: 400, height: 400}
obstacles:
  - {rectangle: {min: [150, 250], max: [250, 270]}}
  - {circle: {center: [300, 150], radius: 15}}
targets: [[200, 360]]
goal_tolerance: 20
swarm:
  count: 10000
  start: {disc: {center: [200, 90], radius: 70}}
  body_radius: 0.2
  repulsion_radius: 1.0
  dynamics: single_integrator
  max_speed: 2.0
sensors: {count: 8, range_max: 5.0}
controller: {kind: apf, params: {}}
run: {dt: 0.05, replan_period: 0.25, max_time: 20}
