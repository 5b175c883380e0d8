# Tuned apf (tuner: pso, its default settings) with the route at 200 agents: every map family, map seed 0
# (docs/results/robustness.md, "Tuned apf at 200 agents").
#   swarmshape sweep experiments/route-quick-200-apf-tuned.yaml && python experiments/report_robustness.py experiments/route-quick-200-apf-tuned.parquet
strategies: [apf]
params: {tuner: pso}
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
