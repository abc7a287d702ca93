"""Scripted comparison policies for the learner's seat: observation -> action.

All three read only what the learner reads (the ``paper`` observation: 2q signed
sector counts, region 1 first, then region 2) and return an action of
``Discrete(q + 1)``: ``a < q`` moves towards the centre of sector ``a``, ``q``
straight to the goal. None imports torch.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Policy = Callable[[np.ndarray], int]


class RandomPolicy:
    """Uniformly random action, from its own seeded generator."""

    def __init__(self, n_sectors: int = 8, seed: int | None = None) -> None:
        self.n_actions = n_sectors + 1
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> int:
        """A uniformly random action (``obs`` is ignored)."""
        return int(self.rng.integers(self.n_actions))


class GoalPolicy:
    """Always action q: straight towards the goal, whatever the sensor says."""

    def __init__(self, n_sectors: int = 8) -> None:
        self.goal_action = n_sectors

    def __call__(self, obs: np.ndarray) -> int:
        """Action q."""
        return self.goal_action


class FollowGroupPolicy:
    """Move towards the sector with the largest net count of own-group robots.

    The heuristic the paper's Fig. 1(c) describes ("the sector corresponding to
    this action has the largest net amount of individuals"), made precise:

    - per sector j, the score is ``s1_j + s2_j``: the signed counts of region 1
      (the disc) and region 2 (the ring) in that direction added up;
    - if the best score is positive, take the sector action ``argmax_j score_j``
      (ties go to the lowest j, numpy's ``argmax``);
    - otherwise (no sector has more own-group than other-group robots, e.g.
      nobody sensed) take the goal action q.

    Only the first 2q entries are read, so it also runs on ``paper+goal``.
    """

    def __init__(self, n_sectors: int = 8) -> None:
        self.q = n_sectors

    def __call__(self, obs: np.ndarray) -> int:
        """The follow-the-group action for one observation."""
        q = self.q
        obs = np.asarray(obs)
        score = obs[:q] + obs[q : 2 * q]
        best = int(np.argmax(score))
        return best if score[best] > 0 else q


HEURISTICS = ("random", "goal", "follow")


def make_heuristic(name: str, n_sectors: int = 8, seed: int | None = None) -> Policy:
    """``"random"``, ``"goal"`` or ``"follow"`` (see the classes above)."""
    if name == "random":
        return RandomPolicy(n_sectors, seed)
    if name == "goal":
        return GoalPolicy(n_sectors)
    if name == "follow":
        return FollowGroupPolicy(n_sectors)
    raise ValueError(f"unknown heuristic {name!r}: choose from {HEURISTICS}")
