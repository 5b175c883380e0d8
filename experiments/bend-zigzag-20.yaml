# Bends with 3-5 narrowings of 2.5-3.5 m, each on either wall of a leg (zig-zags of baffles), 40 maps
# (map seeds 20-59), 20 agents, the region strategies: members cut off from their region behind a baffle
# walk the route round the turns (docs/results/robustness.md, "Cut-off members follow the route round a zig-zag").
#   swarmshape sweep experiments/bend-zigzag-20.yaml --out experiments/results/bend-zigzag-20.parquet
strategies: [ellipse, polygon, split_merge]
agents: [20]
seeds: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59]
workers: 2
set: {run.record_every: 10}
maps:
  bend-zigzag: {family: bend, params: {narrowings: [3, 5], narrow_width: [2.5, 3.5]}}
