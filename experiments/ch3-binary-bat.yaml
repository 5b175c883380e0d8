# Table 7.5 (issue: metaheuristic tuning): the binary bat swarm on ch3-open-40, 6 agents,
# beside experiments/ch3-tuner-bat.yaml (the continuous bat) and ch3-tuner-none.yaml.
scenarios: [ch3-open-40]
strategies: [binary_bat]
seeds: 10
workers: 2
