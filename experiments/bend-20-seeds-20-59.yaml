# The region strategies on 40 bend maps no other sweep runs (map seeds 20-59, 20 agents): passages that turn
# and baffles that make them zig-zag, where a member cut off from its region walks the route round the turns
# (docs/results/robustness.md, "Cut-off members follow the route round a zig-zag").
#   swarmshape sweep experiments/bend-20-seeds-20-59.yaml --out experiments/results/bend-20-seeds-20-59.parquet
strategies: [ellipse, polygon, split_merge]
agents: [20]
seeds: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59]
workers: 2
set: {run.record_every: 10}
maps:
  bend: {}
