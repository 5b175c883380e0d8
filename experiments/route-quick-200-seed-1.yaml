# The route on generated maps no earlier sweep ran at 200 agents (docs/results/robustness.md): the region
# strategies, every map family x 200 agents x map seed 1 (route-quick-200.yaml runs seed 0; regions-200.yaml
# runs field and rooms on seeds 0-5).
#   swarmshape sweep experiments/route-quick-200-seed-1.yaml && python experiments/report_robustness.py experiments/route-quick-200-seed-1.parquet
strategies: [ellipse, polygon, split_merge]
agents: [200]
seeds: [1]
workers: 2
set: {run.record_every: 10}
maps:
  funnel: {}
  bend: {}
  fork: {family: fork, params: {targets: each}}
  fork-one: {family: fork, params: {targets: one}}
  crossing: {}
  clutter: {}
