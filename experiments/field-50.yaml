# A large swarm among scattered obstacles (docs/results/robustness.md, "A region's centre slides round an
# obstacle"): ellipse, polygon and split_merge x the field and clutter families x 50 agents x 10 maps.
#   swarmshape sweep experiments/field-50.yaml && python experiments/report_robustness.py experiments/field-50.parquet
strategies: [ellipse, polygon, split_merge]
agents: [50]
seeds: 10
workers: 2
set: {run.record_every: 10}
maps:
  field: {}
  clutter: {}
