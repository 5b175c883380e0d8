"""Learning environments on the steppable runtime (the ``rl`` extra: gymnasium, pettingzoo).

* :class:`SwarmParallelEnv` — a PettingZoo ``ParallelEnv``, one agent per robot;
* :class:`SwarmEnv` — a Gymnasium ``Env`` for a centralised controller,
  registered as ``swarmshape/<scenario>`` for every built-in scenario when
  this package is imported (Gymnasium's registry convention: nothing else in
  swarmshape imports it);
* :class:`SwarmVectorEnv` — ``B`` of them stepped as one batch of worlds, the
  same ids' vector entry point (``gymnasium.make_vec(id, num_envs=B,
  vectorization_mode="vector_entry_point")``).
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
except ImportError as err:  # pragma: no cover - the extra is missing
    raise ImportError('swarmshape.envs needs the rl extra: pip install "swarmshape[rl]"') from err

from .core import ExternalCommands, RewardWeights, SwarmCore, agent_observations, agent_rewards
from .gym import SwarmEnv, register_envs
from .parallel import SwarmParallelEnv
from .vector import SwarmVectorEnv

__all__ = ["SwarmParallelEnv", "SwarmEnv", "SwarmVectorEnv", "SwarmCore", "ExternalCommands", "RewardWeights", "register_envs",
           "agent_observations", "agent_rewards"]

register_envs()
