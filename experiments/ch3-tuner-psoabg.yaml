# Tables 3.4/3.5 (issue: metaheuristic tuning): ch3-open-40, 6 agents, apf with tuner psoabg
scenarios: [ch3-open-40]
strategies: [apf]
seeds: 100
workers: 2
set:
  controller.params.tuner: psoabg
  controller.params.tuner_params: {bacteria: 20}
  controller.params.tune_every: 5
