# Table 7.5 (issue: metaheuristic tuning): the binary bat swarm on ch3-open-40, 6 agents,
# beside experiments/ch3-tuner-bat.yaml (the continuous bat) and ch3-tuner-none.yaml.
# kernel: numpy: measured before Θ_i was compiled (the compiled kernel agrees to rounding, not bit for bit).
scenarios: [ch3-open-40]
strategies: [binary_bat]
seeds: 5
workers: 1
set:
  controller.params.safety: false  # the thesis's pure model of Eqs. 3.2-3.5
  controller.params.kernel: numpy
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown"),
# and Θ_i matching v̄_i of Eq. 3.3 also beside arrived neighbours ("Arrived neighbours leave Θ_i's velocity term"),
# now rather than where the neighbours are going ("Θ_i's velocity term matches where the neighbours are going")
params: {route: false, arrival_consensus: false, velocity_consensus: now}
