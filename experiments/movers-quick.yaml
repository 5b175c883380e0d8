# Moving obstacles: every strategy on the two generated families with moving obstacles, 20 agents,
# seeds 0-4 (docs/results/robustness.md, "Moving obstacles push without friction").
#   swarmshape sweep experiments/movers-quick.yaml && python experiments/report_robustness.py experiments/movers-quick.parquet
strategies: [ellipse, polygon, split_merge, apf]
agents: [20]
seeds: 5
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
  clutter: {}
