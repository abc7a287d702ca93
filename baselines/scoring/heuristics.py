"""Scripted comparison policies for the learner's seat: observation -> action.

Every heuristic reads only what the learner reads (the 2q signed sector counts
``s1`` of region 1, then ``s2`` of region 2; with ``observation="paper+goal"``
also the unit vector to the goal and its distance) and returns an action of the
env's action set (``action_set``): ``a < q`` moves towards the centre of sector
``a``; action ``q`` is the goal move (``"sectors+goal"``), standing still
(``"sectors+stay"``) or absent (``"sectors"``). None imports torch.

The *floor family* of the task suite (:mod:`baselines.studies.suite.floors`), fixed
before any of it was measured: ``random``, ``goal``, ``follow``, ``follow-goal`` and
``keeper``. A task's floor at a setup is the best of them there.

Where a heuristic wants "the goal" but the action set has no goal action, it
heads for the sector nearest the goal direction when the observation holds
one; without it ``goal`` is not applicable (:func:`applicable`) and the others
fall back as their docstrings say.

On maps (``"+obstacles"`` observations, whose last q values are each sector's
nearest obstacle as a fraction of r2) every heuristic but ``random`` steers
clear: a move into a sector whose obstacle is nearer than :data:`CLEARANCE`
is replaced by the unblocked sector closest in direction (ties to the lower
sector; kept when every sector is blocked). The goal move (which on a map
follows the route around the obstacles, ``goal_direction="route"``) counts as
a move into the sector of the observed goal direction; without the goal in the
observation it is kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from segswarm.config import OBSERVATIONS

Policy = Callable[[np.ndarray], int]

ACTION_SETS = ("sectors+goal", "sectors", "sectors+stay")

#: With ``"+obstacles"``, a sector move is *blocked* when the nearest obstacle in
#: that sector is closer than this fraction of r2 (r1 = 0.5 m at the defaults).
CLEARANCE = 1 / 3


def sector_units(q: int) -> np.ndarray:
    """(q, 2) unit vectors along the sector centres (the env's action directions)."""
    alpha = math.pi / q + np.arange(q) * (2 * math.pi / q) - math.pi
    return np.stack([np.cos(alpha), np.sin(alpha)], axis=1)


class _SectorPolicy:
    """What the heuristics share: the action set and the goal move."""

    def __init__(
        self,
        n_sectors: int = 8,
        action_set: str = "sectors+goal",
        observation: str = "paper",
    ) -> None:
        if action_set not in ACTION_SETS:
            raise ValueError(f"action_set must be one of {ACTION_SETS}: {action_set!r}")
        if observation not in OBSERVATIONS:
            raise ValueError(
                f"observation must be one of {OBSERVATIONS}: {observation!r}"
            )
        self.q = n_sectors
        self.action_set = action_set
        self.observation = observation
        self.units = sector_units(n_sectors)

    @property
    def knows_goal(self) -> bool:
        """The goal action exists or the observation holds the goal direction."""
        return self.action_set == "sectors+goal" or "+goal" in self.observation

    def __call__(self, obs: np.ndarray) -> int:
        """The heuristic's action, steered clear of obstacles (module doc)."""
        return self.clear(obs, self.choose(obs))

    def choose(self, obs: np.ndarray) -> int:
        """The heuristic's action before obstacles are considered."""
        raise NotImplementedError

    def clear(self, obs: np.ndarray, action: int) -> int:
        """``action``, or the nearest unblocked sector if it heads into an obstacle."""
        if not self.observation.endswith("+obstacles"):
            return action
        if action < self.q:
            heading = self.units[action]
        else:
            unit = self.goal_unit(obs)
            if unit is None or self.action_set != "sectors+goal":
                return action  # standing still, or a goal move it cannot see
            heading = unit
        near = np.asarray(obs[-self.q :], dtype=np.float64)
        free = near >= CLEARANCE
        # Rounded so that sectors at equal angles tie exactly (lowest wins).
        cos = np.round(self.units @ heading, 9)
        if free[int(np.argmax(cos))] or not free.any():
            return action
        return int(np.argmax(np.where(free, cos, -np.inf)))

    def goal_unit(self, obs: np.ndarray) -> np.ndarray | None:
        """The unit vector to the goal, if the observation has it."""
        if "+goal" not in self.observation:
            return None
        return np.asarray(obs[2 * self.q : 2 * self.q + 2], dtype=np.float64)

    def goal_move(self, obs: np.ndarray) -> int | None:
        """Action q, else the sector nearest the goal direction, else ``None``."""
        if self.action_set == "sectors+goal":
            return self.q
        unit = self.goal_unit(obs)
        if unit is None:
            return None
        return int(np.argmax(self.units @ unit))

    def scores(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s1``, ``s2`` and their sum per sector."""
        o = np.asarray(obs, dtype=np.float64)
        s1, s2 = o[: self.q], o[self.q : 2 * self.q]
        return s1, s2, s1 + s2


class RandomPolicy:
    """Uniformly random action, from its own seeded generator."""

    def __init__(
        self,
        n_sectors: int = 8,
        seed: int | None = None,
        action_set: str = "sectors+goal",
    ) -> None:
        self.n_actions = n_sectors if action_set == "sectors" else n_sectors + 1
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> int:
        """A uniformly random action (``obs`` is ignored)."""
        return int(self.rng.integers(self.n_actions))


class GoalPolicy(_SectorPolicy):
    """Always the goal move: action q, or the sector nearest the goal direction.

    Not applicable without the goal action and without the goal in the
    observation (it raises on construction).
    """

    def __init__(
        self,
        n_sectors: int = 8,
        action_set: str = "sectors+goal",
        observation: str = "paper",
    ) -> None:
        super().__init__(n_sectors, action_set, observation)
        if not self.knows_goal:
            raise ValueError(
                "the goal heuristic needs the goal action (action_set="
                "'sectors+goal') or the goal in the observation ('paper+goal')"
            )

    def choose(self, obs: np.ndarray) -> int:
        """The goal move."""
        move = self.goal_move(obs)
        assert move is not None  # checked in __init__
        return move


class FollowGroupPolicy(_SectorPolicy):
    """Move towards the sector with the largest net count of own-group robots.

    The heuristic the paper's Fig. 1(c) describes ("the sector corresponding to
    this action has the largest net amount of individuals"), made precise:

    - per sector j, the score is ``s1_j + s2_j``: the signed counts of region 1
      (the disc) and region 2 (the ring) in that direction added up;
    - if the best score is at least ``threshold`` (1: positive), take the
      sector action ``argmax_j score_j`` (ties go to the lowest j, numpy's
      ``argmax``);
    - otherwise (no sector has enough more own-group than other-group robots,
      e.g. nobody sensed) the fallback: the goal move; without one, standing
      still (``"sectors+stay"``), else the best sector all the same.

    Only the first 2q entries and the goal direction are read (and, with
    ``"+obstacles"``, the obstacle values to steer clear: module doc).
    """

    def __init__(
        self,
        n_sectors: int = 8,
        action_set: str = "sectors+goal",
        observation: str = "paper",
        threshold: int = 1,
    ) -> None:
        super().__init__(n_sectors, action_set, observation)
        self.threshold = threshold

    def fallback(self, obs: np.ndarray, score: np.ndarray) -> int:
        """The goal move, else stay, else the best sector."""
        move = self.goal_move(obs)
        if move is not None:
            return move
        if self.action_set == "sectors+stay":
            return self.q
        return int(np.argmax(score))

    def choose(self, obs: np.ndarray) -> int:
        """The follow-the-group action for one observation."""
        _, _, score = self.scores(obs)
        best = int(np.argmax(score))
        return best if score[best] >= self.threshold else self.fallback(obs, score)


class KeeperPolicy(FollowGroupPolicy):
    """A hand-written rule that keeps a mate near and dodges other groups.

    Fixed before the floors were measured; reads the same observation:

    1. **Dodge.** If region 1 holds a net majority of other-group robots in
       some sectors (``s1_j < 0``), move away from them: among the sectors not
       holding such a majority and within 90° of the direction pointing away
       from them (their centres weighted by ``|s1_j|``), take the one with the
       best ``score_j + cos(angle to the away direction)``; if none qualifies,
       stand still when the action set allows it, else go straight away.
    2. **Travel with the group.** Else, if a mate is in region 1 (``s1_j > 0``),
       the learner is inside its group: do what the group does, the goal move;
       without one, the best region-2 sector among those whose region 1 is
       empty (not into a mate), else the best sector.
    3. **Rejoin.** Else, if some sector has a positive score (mates only in the
       ring), head for it; when the goal direction is observed, prefer mates
       towards it (``score_j + 0.5 cos(angle to the goal)`` over the positive
       sectors).
    4. **Nobody to follow.** Else the fallback of ``follow``.
    """

    def choose(self, obs: np.ndarray) -> int:
        """The keeper action for one observation."""
        s1, s2, score = self.scores(obs)
        hazard = s1 < 0
        if hazard.any():
            away = -(np.abs(s1) * hazard) @ self.units
            norm = float(np.hypot(away[0], away[1]))
            cos_away = self.units @ (away / max(norm, 1e-12))
            ok = ~hazard & (cos_away > 0)
            if ok.any():
                return int(np.argmax(np.where(ok, score + cos_away, -np.inf)))
            if self.action_set == "sectors+stay":
                return self.q
            return int(np.argmax(cos_away))
        if (s1 > 0).any():
            move = self.goal_move(obs)
            if move is not None:
                return move
            free = s1 == 0
            if free.any() and (s2[free] > 0).any():
                return int(np.argmax(np.where(free, s2, -np.inf)))
            return int(np.argmax(score))
        if score.max() > 0:
            unit = self.goal_unit(obs)
            value = score if unit is None else score + 0.5 * (self.units @ unit)
            return int(np.argmax(np.where(score > 0, value, -np.inf)))
        return self.fallback(obs, score)


HEURISTICS = ("random", "goal", "follow", "follow-goal", "keeper")


def applicable(
    name: str, action_set: str = "sectors+goal", observation: str = "paper"
) -> bool:
    """Whether heuristic ``name`` can act under this action set and observation."""
    if name not in HEURISTICS:
        raise ValueError(f"unknown heuristic {name!r}: choose from {HEURISTICS}")
    return name != "goal" or action_set == "sectors+goal" or "+goal" in observation


def make_heuristic(
    name: str,
    n_sectors: int = 8,
    seed: int | None = None,
    *,
    action_set: str = "sectors+goal",
    observation: str = "paper",
) -> Policy:
    """A heuristic of :data:`HEURISTICS` by name (see the classes above).

    ``follow-goal`` is ``follow`` with threshold 2: it follows only a sector
    holding a net two or more own-group robots, else takes the goal move.
    """
    if name == "random":
        return RandomPolicy(n_sectors, seed, action_set)
    if name == "goal":
        return GoalPolicy(n_sectors, action_set, observation)
    if name == "follow":
        return FollowGroupPolicy(n_sectors, action_set, observation)
    if name == "follow-goal":
        return FollowGroupPolicy(n_sectors, action_set, observation, threshold=2)
    if name == "keeper":
        return KeeperPolicy(n_sectors, action_set, observation)
    raise ValueError(f"unknown heuristic {name!r}: choose from {HEURISTICS}")
