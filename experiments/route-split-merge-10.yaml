# split_merge with the route on generated maps, ten maps per family (docs/results/robustness.md):
# every map family x 20 agents x map seeds 0-9 (seeds 0-4 are route-quick.yaml's split_merge cells).
#   swarmshape sweep experiments/route-split-merge-10.yaml && python experiments/report_robustness.py experiments/route-split-merge-10.parquet
strategies: [split_merge]
agents: [20]
seeds: 10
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
