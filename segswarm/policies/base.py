"""The scripted-policy interface.

A scripted policy drives the robots that are not learners. Once per control step
the env hands it a :class:`SwarmView` (arrays of all robots, this step's neighbour
search, which robots it controls) and the policy returns a velocity for every
robot; the env uses only the rows of the robots the policy controls. Policies may
keep state between steps (FL-ORCA keeps last step's flags), one row per robot;
it is reset with every episode (``reset``), or for some robots only
(``reset_rows``, when one of several batched worlds starts a new episode).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Protocol

import numpy as np

from segswarm._validate import reject_unknown
from segswarm.policies.orca import orca_velocities
from segswarm.sim.neighbors import Neighbors


@dataclass(frozen=True)
class SwarmView:
    """What a scripted policy sees of the world at one control step.

    Attributes:
        positions: (n, 2) robot positions, m.
        velocities: (n, 2) robot velocities after the last step, m/s.
        groups: (n,) group of each robot.
        goals: (n_groups, 2) goal of each group, m.
        neighbors: Pairs within r2 and each robot's nearest ``max_neighbors``.
        controlled: (n,) bool, robots this policy drives (the others are learners:
            obstacles that do not reciprocate).
        speed: Maximum speed w, m/s.
        robot_radius: m.
        r1: Inner sensing radius, m.
        r2: Outer sensing radius, m.
        dt: Control period, s.
        rng: The env's generator, for any randomness the policy needs.
    """

    positions: np.ndarray
    velocities: np.ndarray
    groups: np.ndarray
    goals: np.ndarray
    neighbors: Neighbors
    controlled: np.ndarray
    speed: float
    robot_radius: float
    r1: float
    r2: float
    dt: float
    rng: np.random.Generator


class PolicyConfig:
    """Mixin for frozen policy-config dataclasses: strict keyword construction."""

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> Any:
        """Build the config, rejecting unknown keys with the nearest valid one."""
        reject_unknown(cls, kwargs)
        return cls(**kwargs)

    def as_dict(self) -> dict[str, Any]:
        """Field values, for logs and result tables."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]


class ScriptedPolicy(Protocol):
    """What the env needs of a scripted group policy.

    A control step's velocities are ``avoid(view, preferred(view))``: two stages,
    so that benchmarks can time flocking and collision avoidance apart.
    """

    name: ClassVar[str]
    config_cls: ClassVar[type[PolicyConfig]]

    def reset(self, n_robots: int) -> None:
        """Forget any state of the previous episode (state for ``n_robots`` rows)."""

    def reset_rows(self, rows: np.ndarray) -> None:
        """Give the state of robots ``rows`` the values a fresh ``reset`` gives.

        One policy can drive several worlds batched together (robot rows world
        after world); when one world starts a new episode only its rows reset.
        """

    def preferred(self, view: SwarmView) -> np.ndarray:
        """(n, 2) preferred velocities (what the robot would do alone)."""
        ...

    def avoid(self, view: SwarmView, pref: np.ndarray) -> np.ndarray:
        """(n, 2) velocities made collision-free (ORCA), or ``pref`` unchanged.

        Every row is computed; the env uses only the ``view.controlled`` ones.
        """
        ...


def clip_norm(v: np.ndarray, max_norm: float = 1.0) -> np.ndarray:
    """Scale rows of ``v`` (..., 2) down to norm <= max_norm (zero stays zero)."""
    norm = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)
    scale = np.where(norm > max_norm, max_norm / np.maximum(norm, 1e-300), 1.0)
    return v * scale[..., None]


def goal_directions(view: SwarmView) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors to each robot's goal and the distances, (n, 2) and (n,)."""
    to_goal = view.goals[view.groups] - view.positions
    dist = np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
    unit = to_goal / np.maximum(dist, 1e-12)[:, None]
    return unit, dist


def arrival_velocity(
    direction: np.ndarray,
    goal_unit: np.ndarray,
    goal_dist: np.ndarray,
    speed: float,
    arrival_radius: float,
) -> np.ndarray:
    """Preferred velocity with arrival at the goal.

    Inside ``arrival_radius`` head straight to the goal, slowing linearly to a stop
    on it; elsewhere ``speed * direction`` (direction clipped to norm 1).
    """
    v = speed * clip_norm(direction)
    inside = goal_dist < arrival_radius
    slow = goal_unit * (speed * goal_dist / arrival_radius)[:, None]
    return np.where(inside[:, None], slow, v)


def orca_responsibility(view: SwarmView) -> np.ndarray:
    """(n, k) share of avoidance each robot takes against each knn neighbour.

    Half against scripted robots (they reciprocate), all of it against learners
    (which follow their own policy and do not avoid).
    """
    knn = view.neighbors.knn
    nb_controlled = view.controlled[np.maximum(knn, 0)]
    return np.where(nb_controlled, 0.5, 1.0)


def orca_step(
    view: SwarmView, pref: np.ndarray, tau: float, margin: float
) -> np.ndarray:
    """Make preferred velocities collision-free with ORCA (learners as obstacles)."""
    return orca_velocities(
        view.positions,
        view.velocities,
        pref,
        view.neighbors.knn,
        view.robot_radius + margin,
        view.speed,
        tau,
        view.dt,
        orca_responsibility(view),
    )
