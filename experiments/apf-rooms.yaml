# apf on rooms maps, 20 agents, map seeds 0-19 (docs/results/robustness.md, "apf agents on another way round"):
#   swarmshape sweep experiments/apf-rooms.yaml && python experiments/report_robustness.py experiments/apf-rooms.parquet
strategies: [apf]
agents: [20]
seeds: 20
workers: 2
set: {run.record_every: 10}
maps:
  rooms: {}
