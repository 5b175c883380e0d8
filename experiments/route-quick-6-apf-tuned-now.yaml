# Tuned apf (Chapter 3's gain tuning, tuner: pso, its default settings) with the route, on generated maps:
# every map family x 6 agents x 5 maps (map seed = run seed) (docs/results/robustness.md, "Tuned apf").
# Θ_i as Eq. 3.22 prints it (velocity_consensus: now, apart_progress: swarm): the "before" of docs/results/robustness.md, "Tuned apf: Θ_i's velocity reference, agents cut off".
#   swarmshape sweep experiments/route-quick-6-apf-tuned-now.yaml && python experiments/report_robustness.py experiments/route-quick-6-apf-tuned-now.parquet
strategies: [apf]
params: {tuner: pso, velocity_consensus: now, apart_progress: swarm}
agents: [6]
seeds: 5
workers: 2
set: {run.record_every: 10}
maps:
  funnel: {}
  bend: {}
  field: {}
  rooms: {}
  fork: {family: fork, params: {targets: each}}
  fork-one: {family: fork, params: {targets: one}}
  crossing: {}
  clutter: {}
