# Issue 4 acceptance: ch5-irregular-50 (14 agents) with polygon, 10 seeds
scenarios: [ch5-irregular-50]
strategies: [polygon]
seeds: 10
workers: 2
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown")
params: {route: false}
