# Moving obstacles and agent contacts: every strategy on the two generated families with moving
# obstacles, 20 and 50 agents, ten maps each (map seed = run seed), with the route
# (docs/results/robustness.md, "Movers keep a way out").
#   swarmshape sweep experiments/movers-contacts.yaml && python experiments/report_robustness.py experiments/movers-contacts.parquet
strategies: [ellipse, polygon, split_merge, apf]
agents: [20, 50]
seeds: 10
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
  clutter: {}
