"""The binary bat swarm: the thesis's Table 7.5 baseline.

The ``apf`` controller of Chapter 3 whose gains are tuned every step by the
binary bat algorithm (:class:`swarmshape.tuning.binary_bat.BinaryBat`)
instead of the continuous one: the same Θ_i (Eq. 3.22), the same bounds,
gains coded on bits. Registered as its own strategy so that comparisons
read ``--strategy binary_bat`` against ``--strategy apf --set
controller.params.tuner=bat``.
"""

from __future__ import annotations

from .apf import FULL_ATTRACTION_AGENTS, APFStrategy

__all__ = ["BinaryBatStrategy"]


class BinaryBatStrategy(APFStrategy):
    """``apf`` with ``tuner: bbat`` by default; every ``apf`` parameter applies."""

    name = "binary_bat"

    def __init__(
        self,
        *,
        k_a: float = 2.0,
        k_v: float = 0.8,
        k_r: float = 6.0,
        k_oa: float = 25.0,
        k_g: float = 2.0,
        delta: float = 4.0,
        goal_speed: float = 0.7,
        goal_slow_radius: float | None = None,
        neighbor_radius: float | None = None,
        tuner: str = "bbat",
        tuner_params: dict | None = None,
        tune_every: int = 1,
        lookahead: float = 0.5,
        gain_bounds: list | None = None,
        theta_weights: list | None = None,
        neighbours_k: int = 6,
        kernel: str = "auto",
        neighbour_motion: str = "static",
        safety: bool = True,
        arrival_consensus: bool = True,
        velocity_consensus: str = "goal",
        apart_progress: str = "own",
        attraction_agents: int | None = FULL_ATTRACTION_AGENTS,
        route=True,
        tour: bool = True,
    ):
        super().__init__(
            k_a=k_a, k_v=k_v, k_r=k_r, k_oa=k_oa, k_g=k_g, delta=delta, goal_speed=goal_speed,
            goal_slow_radius=goal_slow_radius, neighbor_radius=neighbor_radius, tuner=tuner,
            tuner_params=tuner_params, tune_every=tune_every, lookahead=lookahead, gain_bounds=gain_bounds,
            theta_weights=theta_weights, neighbours_k=neighbours_k, kernel=kernel,
            neighbour_motion=neighbour_motion, safety=safety, arrival_consensus=arrival_consensus,
            velocity_consensus=velocity_consensus, apart_progress=apart_progress,
            attraction_agents=attraction_agents, route=route, tour=tour,
        )
