# Table 3.6: the bat-tuned apf (the thesis's "proposed strategy") with 6, 12 and 30 agents.
# Tuning every step; 10 seeds (a 30-agent run costs 15-60 s of wall time with the compiled Θ_i).
scenarios: [ch3-open-40]
strategies: [apf]
agents: [6, 12, 30]
seeds: 10
workers: 2
set:
  goal_tolerance: 7.0
  controller.params.tuner: bat
