"""What the stages of a control step hand on: one record per stage's result.

:class:`segswarm.episode.Episode` runs the stages; this module holds what they
produce, so that the layers on top (the ParallelEnv, the vector env) read the
records without the episode's workings: :class:`Sensing` (what
:meth:`~segswarm.episode.Episode.sense` finds at a step's positions),
:class:`Verdict` (how :meth:`~segswarm.episode.Episode.judge` judged the
learners that acted), :class:`Transition` (all a step gives back to the env
layers), the keys of every learner's info (:data:`INFO_KEYS`) and the names of
the timed stages (:data:`STAGES`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from segswarm.sim.neighbors import Neighbors
from segswarm.sim.sensing import SensorReading

# Wall-time stages of a step, accumulated in ``Episode.stage_seconds``.
STAGES = ("policy", "orca", "physics", "neighbors", "observations")
# Every learner's info, at reset and at every step, has exactly these keys.
INFO_KEYS = (
    "outcome",
    "distance_to_goal",
    "group_distance_to_goal",
    "swarm_segregated",
    "collisions_so_far",
    "robot_index",
)


@dataclass(frozen=True)
class Sensing:
    """What is sensed at the positions of one step.

    Attributes:
        neighbors: The neighbour search (pairs within r2), reused by everyone.
        goal_distance: (k,) each learner's distance to its group's goal, m.
        group_goal_distance: (n_groups,) each group's mean distance to its goal.
        sensor: The learners' sensors, one row per learner (agent order).
    """

    neighbors: Neighbors
    goal_distance: np.ndarray
    group_goal_distance: np.ndarray
    sensor: SensorReading


@dataclass(frozen=True)
class Verdict:
    """How the learners that acted in a step fared, one row per learner.

    Attributes:
        learners: (j,) the judged learners' indices, in agent order.
        outcomes: (j,) :class:`Outcome` codes (TIMEOUT for the truncated).
        rewards: (j,) rewards.
        terminated: (j,) bool, success or a failure ended the learner's episode.
        truncated: (j,) bool, ``max_steps`` cut it short.
        timed_out: The step reached ``max_steps``.
    """

    learners: np.ndarray
    outcomes: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    timed_out: bool

    @property
    def done(self) -> np.ndarray:
        """(j,) bool, the learner's episode ended at this step."""
        return self.terminated | self.truncated


@dataclass(frozen=True)
class Transition:
    """One step for the learners that acted in it (rows as in ``verdict``).

    Attributes:
        verdict: Outcomes, rewards and done flags.
        observations: (j, obs_size) float32 observations after the step.
        infos: One info record (keys :data:`INFO_KEYS`) per learner.
    """

    verdict: Verdict
    observations: np.ndarray
    infos: list[dict[str, Any]]


__all__ = ["INFO_KEYS", "STAGES", "Sensing", "Transition", "Verdict"]
