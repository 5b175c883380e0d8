# Table 6.3's runs judged with a goal tolerance that holds the whole swarm's region.
# ch6-dynamic-targets uses 10 m, enough for an even three-way split of 50 agents (sub-regions ~8 m) but
# not for a group that took most of the swarm (uneven splits: docs/interpretation.md, "A group larger
# than the goal disc"); 14 m holds the whole 50-agent region (radius 13.7 m). split_merge does not use
# the tolerance, so the trajectories are those of Table 6.3 up to the (earlier) end of each run.
# N = 250 and 1,000: where most of Table 6.3's failures leave only a few per cent of the agents out.
scenarios: [ch6-dynamic-targets]
strategies: [split_merge]
agents: [250, 1000]
seeds: 10
scale_world: true
workers: 2
set:
  goal_tolerance: 14.0
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown")
params: {route: false, tour: false}
