# Tuned apf (tuner: pso, its default settings) with the route on 20 more rooms maps (map seeds 5-24, beyond
# route-quick's 0-4), 6 and 20 agents: agents cut off from the swarm by a room's wall
# (docs/results/robustness.md, "Tuned apf: agents cut off").
#   swarmshape sweep experiments/rooms-apf-tuned-seeds-5-24.yaml && python experiments/report_robustness.py experiments/rooms-apf-tuned-seeds-5-24.parquet
strategies: [apf]
params: {tuner: pso}
agents: [6, 20]
seeds: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
workers: 2
set: {run.record_every: 10}
maps:
  rooms: {}
