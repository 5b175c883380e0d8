# Table 3.6 with the bat-tuned apf whose Θ_i moves the neighbours on at their observed
# velocities (neighbour_motion: constant_velocity; docs/interpretation.md, Chapter 3):
# the variant without the contacts of experiments/ch3-table-3-6-bat.yaml. Compiled Θ_i.
scenarios: [ch3-open-40]
strategies: [apf]
agents: [6, 12, 30]
seeds: 5
workers: 1
set:
  controller.params.safety: false  # the thesis's pure model of Eqs. 3.2-3.5
  goal_tolerance: 7.0
  controller.params.tuner: bat
  controller.params.neighbour_motion: constant_velocity
# the thesis's behaviour: straight at the target, no shared map (docs/interpretation.md, "Navigating the unknown"),
# and Θ_i matching v̄_i of Eq. 3.3 also beside arrived neighbours ("Arrived neighbours leave Θ_i's velocity term"),
# now rather than where the neighbours are going ("Θ_i's velocity term matches where the neighbours are going")
params: {route: false, arrival_consensus: false, velocity_consensus: now}
