# apf at 200 agents on bend, field and rooms, map seeds 0-2 (docs/results/robustness.md,
# "apf agents on another way round"):
#   swarmshape sweep experiments/apf-200.yaml && python experiments/report_robustness.py experiments/apf-200.parquet
strategies: [apf]
agents: [200]
seeds: 3
workers: 2
set: {run.record_every: 10}
maps:
  field: {}
  rooms: {}
  bend: {}
