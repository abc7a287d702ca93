"""Goal-seeking + ORCA: the simplest group policy, for ad-hoc-teamwork studies.

Each scripted robot prefers ``goal_unit + cohesion * c`` (c: offset to the mean of
its own-group neighbours, clipped to norm 1), scaled to the robot speed, with
arrival at the goal, and ORCA makes it collision-free. ``cohesion=0`` is plain
goal-seeking ORCA.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from segswarm._validate import check_float
from segswarm.policies.base import (
    PolicyConfig,
    SwarmView,
    arrival_velocity,
    clip_norm,
    flock_neighbors,
    goal_directions,
    orca_step,
)


@dataclass(frozen=True)
class GoalOrcaConfig(PolicyConfig):
    """Parameters of the goal-seeking ORCA policy.

    Attributes:
        cohesion: Weight of the pull towards the own-group neighbours' mean.
        orca_tau: ORCA time horizon, s.
        orca_margin: Safety margin added to the robot radius in ORCA, m.
        arrival_radius: Distance to the goal under which robots slow to a stop, m;
            ``None`` uses the env's r1.
        speed_factor: Preferred speed as a fraction of w, in (0, 1].
    """

    cohesion: float = 0.0
    orca_tau: float = 3.0
    orca_margin: float = 0.05
    arrival_radius: float | None = None
    speed_factor: float = 1.0

    def __post_init__(self) -> None:
        """Validate the fields."""
        # Stored as plain Python floats (numpy scalars are accepted).
        put = object.__setattr__
        put(
            self,
            "cohesion",
            check_float("cohesion", self.cohesion, 0.0, 1e3, low_open=False),
        )
        put(
            self,
            "speed_factor",
            check_float("speed_factor", self.speed_factor, 0.0, 1.0),
        )
        put(self, "orca_tau", check_float("orca_tau", self.orca_tau, 0.0, 1e3))
        put(
            self,
            "orca_margin",
            check_float("orca_margin", self.orca_margin, 0.0, 1.0, low_open=False),
        )
        if self.arrival_radius is not None:
            put(
                self,
                "arrival_radius",
                check_float("arrival_radius", self.arrival_radius, 0.0, 1e3),
            )


def own_group_cohesion(view: SwarmView) -> tuple[np.ndarray, np.ndarray]:
    """Per robot: offset to own-group knn mean (n, 2) and own-group count (n,)."""
    knn = flock_neighbors(view)
    valid = knn >= 0
    nb = np.maximum(knn, 0)
    own = valid & (view.groups[nb] == view.groups[:, None])
    cnt = own.sum(axis=1)
    off = view.positions[nb] - view.positions[:, None, :]
    c = (off * own[..., None]).sum(axis=1) / np.maximum(cnt, 1)[:, None]
    return c, cnt


class GoalOrcaPolicy:
    """Goal-seeking (optionally cohesive) robots made collision-free by ORCA."""

    name: ClassVar[str] = "goal-orca"
    config_cls: ClassVar[type[PolicyConfig]] = GoalOrcaConfig

    def __init__(self, config: GoalOrcaConfig | None = None) -> None:
        self.config = config or GoalOrcaConfig()

    def reset(self, n_robots: int) -> None:
        """Stateless: nothing to forget."""

    def reset_rows(self, rows: np.ndarray) -> None:
        """Stateless: nothing to forget."""

    def avoid(self, view: SwarmView, pref: np.ndarray) -> np.ndarray:
        """ORCA on the preferred velocities."""
        return orca_step(view, pref, self.config.orca_tau, self.config.orca_margin)

    def preferred(self, view: SwarmView) -> np.ndarray:
        """Goal direction (+ cohesion), with arrival."""
        cfg = self.config
        unit, dist = goal_directions(view)
        direction = unit
        if cfg.cohesion > 0:
            c, _ = own_group_cohesion(view)
            direction = unit + cfg.cohesion * clip_norm(c)
        arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
        return arrival_velocity(
            direction, unit, dist, view.robot_speeds * cfg.speed_factor, arrive
        )
