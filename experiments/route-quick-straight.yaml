# The route over the shared occupancy map, on generated maps (docs/results/robustness.md, "Route on and off"):
# the cells of route-quick.yaml with `route: false`: straight at the target, the thesis's behaviour.
#   swarmshape sweep experiments/route-quick-straight.yaml && python experiments/report_robustness.py experiments/route-quick-straight.parquet
# The same cells with the route: experiments/route-quick.yaml.
strategies: [ellipse, polygon, split_merge, apf]
agents: [20]
seeds: 5
workers: 2
set: {run.record_every: 10}
params: {route: false}
maps:
  funnel: {}
  bend: {}
  field: {}
  rooms: {}
  fork: {family: fork, params: {targets: each}}
  fork-one: {family: fork, params: {targets: one}}
  crossing: {}
  clutter: {}
