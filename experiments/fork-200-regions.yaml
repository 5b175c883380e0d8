# The region strategies on the 200-agent fork maps, a target at the end of each lane, map seeds 0-1
# (docs/results/robustness.md, "A region's room: an easy squeeze"):
#   swarmshape sweep experiments/fork-200-regions.yaml --out F.parquet
strategies: [ellipse, polygon]
agents: [200]
seeds: [0, 1]
workers: 2
set: {run.record_every: 10}
maps:
  fork: {family: fork, params: {targets: each}}
