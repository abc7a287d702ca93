"""Registers ``segswarm/Segregation-v0`` with PettingZoo's and Gymnasium's registries.

Called once by ``import segswarm``; registering again is a no-op.
"""

from __future__ import annotations

import gymnasium
from pettingzoo.env_registry import registration as pz_registration

ENV_ID = "segswarm/Segregation-v0"


def register_envs() -> None:
    """Register the ParallelEnv (PettingZoo) and single-learner view (Gymnasium)."""
    if ENV_ID not in pz_registration.parallel_registry:
        pz_registration.register(
            "parallel", ENV_ID, entry_point="segswarm.env:parallel_env"
        )
    if ENV_ID not in pz_registration.aec_registry:
        pz_registration.register("aec", ENV_ID, entry_point="segswarm.env:env")
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="segswarm.gym_env:SegregationGymEnv",
            vector_entry_point="segswarm.vector:make_vector_env",
            max_episode_steps=None,
            disable_env_checker=False,
        )
