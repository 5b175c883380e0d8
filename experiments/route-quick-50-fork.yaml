# The fork family with a target in every lane at 50 agents (docs/results/robustness.md, "Fork lanes for the
# whole swarm"): every strategy x 3 maps (map seed = run seed), with the route (the default).
#   swarmshape sweep experiments/route-quick-50-fork.yaml && python experiments/report_robustness.py experiments/route-quick-50-fork.parquet
# The fork cells of route-quick-50.yaml, on the maps whose lanes hold the whole swarm.
# The table of 2026-12-18: experiments/results/route-quick-50-fork.parquet
strategies: [ellipse, polygon, split_merge, apf]
agents: [50]
seeds: 3
workers: 2
set: {run.record_every: 10}
maps:
  fork: {family: fork, params: {targets: each}}
