# Table 6.2 (scenario 1 = Fig. 6.9): split and rejoin, N = 50 ... 1,000, 10 seeds.
# The world is scaled by sqrt(N / 100) so the map keeps its proportion to the swarm's region.
scenarios: [ch6-split-rejoin-40]
strategies: [split_merge]
agents: [50, 100, 250, 500, 1000]
seeds: 10
scale_world: true
workers: 2
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown")
params: {route: false, tour: false}
