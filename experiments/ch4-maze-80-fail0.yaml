# Issue 3 acceptance: ch4-maze-80, 50 agents, 10 seeds, 0 % actuator failures at t = 14 s
scenarios: [ch4-maze-80]
strategies: [ellipse]
seeds: 10
workers: 2
set:
  run.max_time: 400
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown")
params: {route: false}
