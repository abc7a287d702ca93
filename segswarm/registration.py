"""Registers the env ids with PettingZoo's and Gymnasium's registries.

``segswarm/Segregation-v1`` is the default config (the ``assisted`` task, kept
as it was: simple rules solve it). ``segswarm/Segregation-v2`` is the default
world of the benchmark: a claim task, where the best policy known in the
learner's action set is at least 25 points above the searched floor
(:data:`V2_TASK` at :data:`V2_SETUP`; Gymnasium's convention: a new version,
not a changed ``-v1``). Every task of :mod:`segswarm.tasks` has its own id,
``segswarm/Segregation-<Title>-v1`` (its training split; ``split="test"`` as a
keyword gives the scoring one). Called once by ``import segswarm``;
registering again is a no-op.
"""

from __future__ import annotations

import gymnasium
from pettingzoo.env_registry import registration as pz_registration

from segswarm.tasks import TASKS

ENV_ID = "segswarm/Segregation-v1"
ENV_ID_V2 = "segswarm/Segregation-v2"
#: The task and setup of ``segswarm/Segregation-v2``: the swarm ignores the
#: learner, 10 robots in each of 3 groups.
V2_TASK = "unassisted"
V2_SETUP = (10, 3)


def register_envs() -> None:
    """Register the ParallelEnv (PettingZoo) and single-learner view (Gymnasium)."""
    _register(ENV_ID, {})
    robots, groups = V2_SETUP
    _register(
        ENV_ID_V2,
        {"task": V2_TASK, "robots_per_group": robots, "n_groups": groups},
    )
    for task in TASKS.values():
        _register(task.id, {"task": task.name})


def _register(env_id: str, kwargs: dict[str, str | int]) -> None:
    if env_id not in pz_registration.parallel_registry:
        pz_registration.register(
            "parallel", env_id, entry_point="segswarm.env:parallel_env", kwargs=kwargs
        )
    if env_id not in pz_registration.aec_registry:
        pz_registration.register(
            "aec", env_id, entry_point="segswarm.aec:env", kwargs=kwargs
        )
    if env_id not in gymnasium.registry:
        gymnasium.register(
            id=env_id,
            entry_point="segswarm.gym_env:SegregationGymEnv",
            vector_entry_point="segswarm.vector:make_vector_env",
            max_episode_steps=None,
            disable_env_checker=False,
            kwargs=kwargs,
        )
