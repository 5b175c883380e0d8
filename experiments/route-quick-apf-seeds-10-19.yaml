# The route on generated maps no earlier sweep ran (docs/results/robustness.md): apf with fixed gains,
# every map family x 20 agents x map seeds 10-19 (route-quick.yaml runs seeds 0-4, route-quick-seeds-5-9.yaml 5-9).
#   swarmshape sweep experiments/route-quick-apf-seeds-10-19.yaml && python experiments/report_robustness.py experiments/route-quick-apf-seeds-10-19.parquet
strategies: [apf]
agents: [20]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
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
