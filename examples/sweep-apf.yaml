# swarmshape sweep examples/sweep-apf.yaml && swarmshape stats examples/sweep-apf.parquet
scenarios: [ch3-open-40]
strategies: [apf]
agents: [6, 12]
seeds: 5
set: {run.max_time: 300}
workers: 2
