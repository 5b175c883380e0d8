# The route over the shared occupancy map, on generated maps (docs/results/robustness.md, "Route on and off"):
# every strategy x every map family x 6 agents x 5 maps (map seed = run seed), with the route (the default).
#   swarmshape sweep experiments/route-quick-6.yaml && python experiments/report_robustness.py experiments/route-quick-6.parquet
# 6 agents (route-quick.yaml runs 20).
strategies: [ellipse, polygon, split_merge, apf]
agents: [6]
seeds: 5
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
