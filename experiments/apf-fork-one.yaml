# apf on fork-one maps (a divider across the way, the one target beyond it), 6 and 20 agents, map seeds 0-19
# (docs/results/robustness.md, "apf agents on another way round"):
#   swarmshape sweep experiments/apf-fork-one.yaml && python experiments/report_robustness.py experiments/apf-fork-one.parquet
strategies: [apf]
agents: [6, 20]
seeds: 20
workers: 2
set: {run.record_every: 10}
maps:
  fork-one: {family: fork, params: {targets: one}}
