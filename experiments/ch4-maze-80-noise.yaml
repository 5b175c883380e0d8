# Issue 3 acceptance: ch4-maze-80 with sensor noise sigma = 0.05 x range_max and 10 % dropout, 10 seeds
scenarios: [ch4-maze-80]
strategies: [ellipse]
seeds: 10
workers: 2
set:
  run.max_time: 400
  sensors.noise_std: 0.25
  sensors.dropout: 0.1
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown")
params: {route: false}
