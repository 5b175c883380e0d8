# Tables 3.4/3.5 (issue: metaheuristic tuning): ch3-open-40, 6 agents, apf with tuner psoabg
scenarios: [ch3-open-40]
strategies: [apf]
seeds: 100
workers: 2
set:
  controller.params.safety: false  # the thesis's pure model of Eqs. 3.2-3.5
  controller.params.tuner: psoabg
  controller.params.tuner_params: {bacteria: 20}
  controller.params.tune_every: 5
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown"),
# and Θ_i matching v̄_i of Eq. 3.3 also beside arrived neighbours ("Arrived neighbours leave Θ_i's velocity term"),
# now rather than where the neighbours are going ("Θ_i's velocity term matches where the neighbours are going")
params: {route: false, arrival_consensus: false, velocity_consensus: now}
