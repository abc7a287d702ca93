"""Differential potentials + ORCA: a segregating swarm from the potential-field family.

Kumar, Garg and Kumar ("Segregation of heterogeneous units in a swarm of robotic
agents", IEEE TAC 2010) showed that robots of several types segregate when the
artificial potential between two robots depends on whether they are of the
same type: same-type pairs settle closer than pairs of different types.
Santos, Pimenta and Chaimowicz ("Segregation of multiple heterogeneous units in
a robotic swarm", ICRA 2014) carried the idea to many groups. Here it drives
navigation rather than segregation in place. For robot i of group k, with
u_j = p_j - p_i over its neighbours (the nearest ``max_neighbors`` within r2),
e_j = u_j / |u_j| and ĝ the unit vector to the goal:

* own group: a spring to the rest distance ``same_distance``, attracting beyond
  it and repelling inside, f_s = mean_j (|u_j| - same_distance) e_j;
* other groups: repulsion only (no attraction across groups, which would pull a
  group into the one it crosses), longer-ranged and stronger,
  f_o = -Σ_j (1 - |u_j| / ``other_distance``) e_j over |u_j| < other_distance,
  turned counterclockwise by ``swirl`` degrees, so that a robot pushed back by
  one ahead of it sidesteps to its right: a head-on pair of groups would
  otherwise balance repulsion against goal attraction and stall (the local
  minimum of potential fields); with the turn both keep right, as FL-ORCA's
  veer does -- our adaptation to crossing traffic;
* direction = ``goal_gain`` ĝ + ``same_gain`` clip(f_s) + ``other_gain``
  clip(f_o), clipped to norm 1 and scaled to ``speed_factor`` w, with arrival,
  then ORCA for safety.

Purely local (no group-level quantity), stateless and without randomness.
"""

from __future__ import annotations

import math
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
class PotentialConfig(PolicyConfig):
    """Parameters of the differential-potential policy.

    Attributes:
        goal_gain: Weight of the unit vector to the goal.
        same_gain: Weight of the own-group spring.
        same_distance: Rest distance of the own-group spring, m.
        other_gain: Weight of the repulsion from other groups.
        other_distance: Range of the repulsion from other groups, m.
        swirl: Counterclockwise turn of the other-group repulsion (a robot
            pushed back sidesteps to its right), degrees in [0, 90].
        speed_factor: Preferred speed as a fraction of w, in (0, 1].
        orca_tau: ORCA time horizon, s.
        orca_margin: Safety margin added to the robot radius in ORCA, m.
        arrival_radius: Distance to the goal under which robots slow to a stop,
            m; ``None`` uses r1.
    """

    goal_gain: float = 1.0
    same_gain: float = 1.0
    same_distance: float = 0.4
    other_gain: float = 2.0
    other_distance: float = 1.5
    swirl: float = 30.0
    speed_factor: float = 1.0
    orca_tau: float = 3.0
    orca_margin: float = 0.1
    arrival_radius: float | None = None

    def __post_init__(self) -> None:
        """Validate the fields."""
        for name in ("goal_gain", "same_gain", "other_gain"):
            check_float(name, getattr(self, name), 0.0, 1e3, low_open=False)
        check_float("same_distance", self.same_distance, 0.0, 1e3)
        check_float("other_distance", self.other_distance, 0.0, 1e3)
        check_float("swirl", self.swirl, 0.0, 90.0, low_open=False)
        check_float("speed_factor", self.speed_factor, 0.0, 1.0)
        check_float("orca_tau", self.orca_tau, 0.0, 1e3)
        check_float("orca_margin", self.orca_margin, 0.0, 1.0, low_open=False)
        if self.arrival_radius is not None:
            check_float("arrival_radius", self.arrival_radius, 0.0, 1e3)


class PotentialPolicy:
    """Differential-potential flocking made collision-free by ORCA (module doc)."""

    name: ClassVar[str] = "potential"
    config_cls: ClassVar[type[PolicyConfig]] = PotentialConfig

    def __init__(self, config: PotentialConfig | None = None) -> None:
        self.config = config or PotentialConfig()

    def reset(self, n_robots: int) -> None:
        """Stateless: nothing to forget."""

    def reset_rows(self, rows: np.ndarray) -> None:
        """Stateless: nothing to forget."""

    def preferred(self, view: SwarmView) -> np.ndarray:
        """(n, 2) preferred velocities from the potentials, with arrival."""
        cfg = self.config
        knn = flock_neighbors(view)
        valid = knn >= 0
        nb = np.maximum(knn, 0)
        u = view.positions[nb] - view.positions[:, None, :]
        d = np.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)
        e = u / np.maximum(d, 1e-12)[..., None]
        own = valid & (view.groups[nb] == view.groups[:, None])
        other = valid & ~own & (d < cfg.other_distance)
        n_own = np.maximum(own.sum(axis=1), 1)[:, None]
        f_same = ((d - cfg.same_distance)[..., None] * e * own[..., None]).sum(1)
        f_same = clip_norm(f_same / n_own)
        fall = (1.0 - d / cfg.other_distance) * other
        push = -(fall[..., None] * e).sum(1)
        c, s = math.cos(math.radians(cfg.swirl)), math.sin(math.radians(cfg.swirl))
        # Rotate counterclockwise by swirl: a push straight back from a robot
        # ahead turns to the pushed robot's right.
        f_other = clip_norm(
            np.stack(
                [c * push[:, 0] - s * push[:, 1], s * push[:, 0] + c * push[:, 1]],
                axis=1,
            )
        )
        ghat, gdist = goal_directions(view)
        direction = (
            cfg.goal_gain * ghat + cfg.same_gain * f_same + cfg.other_gain * f_other
        )
        arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
        return arrival_velocity(
            direction, ghat, gdist, view.robot_speeds * cfg.speed_factor, arrive
        )

    def avoid(self, view: SwarmView, pref: np.ndarray) -> np.ndarray:
        """ORCA on the preferred velocities."""
        return orca_step(view, pref, self.config.orca_tau, self.config.orca_margin)
