# Tuned apf with the route on generated maps, map seeds 0-2: every map family x 20 agents x 3 maps
# (docs/results/robustness.md, "The other tuners on generated maps"); pick the tuner with --param:
#   swarmshape sweep experiments/route-quick-apf-tuned-3.yaml --param tuner=bat --out experiments/route-quick-apf-tuned-bat.parquet
strategies: [apf]
params: {tuner: pso}
agents: [20]
seeds: 3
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
