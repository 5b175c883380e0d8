# Issue 4 acceptance: ch5-irregular-50 (14 agents), polygon and ellipse, 10 seeds
scenarios: [ch5-irregular-50]
strategies: [polygon, ellipse]
seeds: 10
workers: 2
