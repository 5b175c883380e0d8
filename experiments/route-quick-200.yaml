# The route over the shared occupancy map, on generated maps (docs/results/robustness.md, "Route on and off"):
# every strategy x every map family x 200 agents x 1 map (map seed = run seed), with the route (the default).
#   swarmshape sweep experiments/route-quick-200.yaml && python experiments/report_robustness.py experiments/route-quick-200.parquet
# 200 agents (route-quick.yaml runs 20, route-quick-50.yaml 50).
strategies: [ellipse, polygon, split_merge, apf]
agents: [200]
seeds: 1
workers: 2
set: {run.record_every: 10}
maps:
  funnel: {}
  bend: {}
  field: {}
  rooms: {}
  fork: {family: fork, params: {targets: each}}
  fork-one: {family: fork, params: {targets: one}}
  crossing: {}
  clutter: {}
