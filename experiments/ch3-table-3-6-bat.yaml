# Table 3.6: the bat-tuned apf (the thesis's "proposed strategy") with 6, 12 and 30 agents.
# Each tuned run costs minutes at 30 agents (tuning every step), so 5 seeds.
# kernel: numpy: measured before Θ_i was compiled (the compiled kernel agrees to rounding, not bit for bit).
scenarios: [ch3-open-40]
strategies: [apf]
agents: [6, 12, 30]
seeds: 5
workers: 2
set:
  controller.params.safety: false  # the thesis's pure model of Eqs. 3.2-3.5
  goal_tolerance: 7.0
  controller.params.tuner: bat
  controller.params.kernel: numpy
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown"),
# and Θ_i matching v̄_i of Eq. 3.3 also beside arrived neighbours ("Arrived neighbours leave Θ_i's velocity term"),
# now rather than where the neighbours are going ("Θ_i's velocity term matches where the neighbours are going")
params: {route: false, arrival_consensus: false, velocity_consensus: now}
