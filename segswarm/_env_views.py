"""The ParallelEnv's read-only views of its episode (policies, metrics, rendering).

A mixin of :class:`segswarm.env.SegregationEnv`: every property reads the step
core (:class:`segswarm.episode.Episode`) and returns copies, so nothing a caller
does with them changes the episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from segswarm.episode import Episode
from segswarm.sim.neighbors import Neighbors
from segswarm.sim.world import World


class EnvViews:
    """Read-only properties over ``self._episode`` (see the module docstring)."""

    _episode: Episode
    possible_agents: list[str]

    def _require_world(self) -> World:
        return self._episode.world

    @property
    def episode(self) -> Episode:
        """The step core: this episode's arrays and stages (read, don't modify)."""
        return self._episode

    @property
    def episode_over(self) -> bool:
        """True once every learner finished, or at ``max_steps``: call reset()."""
        return bool(self._episode.over)

    @property
    def teammate(self) -> str:
        """The name of the scripted policy this episode's scripted robots run."""
        return str(self._episode.policy.name)

    @property
    def live_agents(self) -> list[str]:
        """Learners still acting (``agents`` minus the frozen ones in "stay" mode)."""
        return [self.possible_agents[i] for i in np.flatnonzero(self._episode.active)]

    @property
    def stage_seconds(self) -> dict[str, float]:
        """Cumulative wall time per stage of step() (:data:`STAGES`), s."""
        return self._episode.stage_seconds

    @stage_seconds.setter
    def stage_seconds(self, value: dict[str, float]) -> None:
        # Benchmarks zero the counters by assigning a fresh dict.
        self._episode.stage_seconds = dict(value)

    @property
    def step_count(self) -> int:
        """Control steps since the last reset."""
        return self._episode.step_count

    @property
    def collisions_so_far(self) -> int:
        """Contact onsets among all robots this episode."""
        return self._episode.collisions_so_far

    @property
    def obstacle_contacts_so_far(self) -> int:
        """Robot-obstacle contact onsets this episode (0 on the empty map)."""
        return self._episode.obstacle_contacts_so_far

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) robot positions (a copy)."""
        return self._episode.positions.copy()

    @property
    def groups(self) -> np.ndarray:
        """(n,) group of each robot (a copy)."""
        self._require_world()
        return self._episode.groups.copy()

    @property
    def goals(self) -> np.ndarray:
        """(n_groups, 2) goals (a copy)."""
        self._require_world()
        return self._episode.goals.copy()

    @property
    def learner_robots(self) -> np.ndarray:
        """(k,) robot index of each learner, in agent order (a copy)."""
        self._require_world()
        return self._episode.learner_robots.copy()

    @property
    def neighbors(self) -> Neighbors:
        """This step's neighbour search (pairs within r2)."""
        return self._episode.sensing.neighbors

    @property
    def last_contacts(self) -> np.ndarray:
        """(c, 2) robot pairs (i < j) in contact during the last step."""
        return self._episode.last_contacts.copy()

    @property
    def last_obstacle_contacts(self) -> np.ndarray:
        """(c, 2) (robot, obstacle index) pairs in contact during the last step."""
        return self._episode.last_obstacle_contacts.copy()

    def snapshot(self) -> dict[str, Any]:
        """Everything a renderer or logger needs about the current step."""
        ep = self._episode
        return {
            "positions": ep.positions.copy(),
            "groups": ep.groups.copy(),
            "goals": ep.goals.copy(),
            "learners": ep.learner_robots[ep.active].astype(np.intp),
            "step": self.step_count,
        }


__all__ = ["EnvViews"]
