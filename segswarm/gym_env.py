"""Gymnasium single-learner view of the segregation task.

``gymnasium.make("segswarm/Segregation-v1", **fields)`` builds this: one learner
(``learner_0``) among scripted robots; observation and action are that learner's.
The episode ends when the learner terminates (success, collision, lost, captured)
or at ``max_steps`` (truncation).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from segswarm.config import SegregationConfig
from segswarm.env import SegregationEnv

AGENT = "learner_0"


class SegregationGymEnv(gymnasium.Env[np.ndarray, np.int64]):
    """One learner of :class:`SegregationEnv` as a Gymnasium env."""

    metadata = SegregationEnv.metadata

    def __init__(
        self,
        config: SegregationConfig | None = None,
        *,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if overrides.get("n_learners", 1) != 1 or (
            config is not None
            and config.n_learners != 1
            and "n_learners" not in overrides
        ):
            raise ValueError(
                "n_learners must be 1 in the Gymnasium single-learner view"
            )
        self.parallel = SegregationEnv(config, render_mode=render_mode, **overrides)
        self.config = self.parallel.config
        self.render_mode = render_mode
        self.observation_space = self.parallel.observation_space(AGENT)
        self.action_space = self.parallel.action_space(AGENT)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the underlying ParallelEnv; return learner_0's obs and info."""
        obs, infos = self.parallel.reset(seed=seed, options=options)
        # One generator: this view's ``np_random`` is the ParallelEnv's own (a
        # second one, seeded by ``gymnasium.Env.reset``, would never be used).
        self._np_random = self.parallel.np_random
        self._np_random_seed = self.parallel.np_random_seed
        return obs[AGENT], infos[AGENT]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step with learner_0's action."""
        obs, rew, term, trunc, infos = self.parallel.step({AGENT: action})
        return obs[AGENT], rew[AGENT], term[AGENT], trunc[AGENT], infos[AGENT]

    def render(self) -> np.ndarray | None:
        """Render through the ParallelEnv."""
        return self.parallel.render()

    def close(self) -> None:
        """Close the ParallelEnv."""
        self.parallel.close()
