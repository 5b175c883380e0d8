# apf with fixed gains and the route at 200 agents: every map family, map seeds 0 and 1
# (docs/results/robustness.md, "Eq. 3.3's attraction in a large swarm").
#   swarmshape sweep experiments/route-quick-200-apf.yaml && python experiments/report_robustness.py experiments/route-quick-200-apf.parquet
strategies: [apf]
agents: [200]
seeds: 2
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
