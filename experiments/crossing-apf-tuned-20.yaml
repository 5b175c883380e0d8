# Tuned apf (tuner: pso) on `crossing` at 20 agents, ten maps (map seed = run seed), with the route:
# agents pressed together by a moving obstacle (docs/results/robustness.md, "Moving obstacles in the safety filter").
#   swarmshape sweep experiments/crossing-apf-tuned-20.yaml && python experiments/report_robustness.py experiments/crossing-apf-tuned-20.parquet
strategies: [apf]
params: {tuner: pso}
agents: [20]
seeds: 10
workers: 2
set: {run.record_every: 10}
maps:
  crossing: {}
