# The region strategies at 200 agents on field and rooms, map seeds 0-5 (docs/results/robustness.md,
# "Frictionless contacts, joins on the agent's side of a wall"):
#   swarmshape sweep experiments/regions-200.yaml && python experiments/report_robustness.py experiments/regions-200.parquet
strategies: [ellipse, polygon]
agents: [200]
seeds: 6
workers: 2
set: {run.record_every: 10}
maps:
  field: {}
  rooms: {}
