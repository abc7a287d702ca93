"""The scripted-policy interface.

A scripted policy drives the robots that are not learners. Once per control step
the env hands it a :class:`SwarmView` (arrays of all robots, this step's neighbour
search, which robots it controls) and the policy returns a velocity for every
robot; the env uses only the rows of the robots the policy controls. Policies may
keep state between steps (FL-ORCA keeps last step's flags), one row per robot;
it is reset with every episode (``reset``), or for some robots only
(``reset_rows``, when one of several batched worlds starts a new episode).

How the scripted robots treat the learners' robots is data of the view, not
knowledge of the policy: four per-robot arrays (:func:`learner_terms` builds
them from the env's switches) say whether a robot counts in its own group's
neighbour terms, in other groups' terms, in its group's shared quantities,
and how much of the ORCA avoidance the scripted robots take against it.
Policies read them through :func:`flock_neighbors` and :func:`orca_step`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Protocol, TypedDict

import numpy as np

from segswarm._validate import reject_unknown
from segswarm.policies.orca import orca_velocities, swarm_velocities
from segswarm.policies.orca_common import per_robot
from segswarm.sim.neighbors import Neighbors
from segswarm.sim.obstacles import padded_gaps
from segswarm.sim.routes import Navigator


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
        flock_mate: (n,) bool, the robot counts in its own group's neighbour
            terms (cohesion, alignment, leaders, view); ``None``: every robot.
        flock_rival: (n,) bool, the robot counts in other groups' neighbour
            terms (separation, repulsion, conflict flags); ``None``: every robot.
        group_member: (n,) bool, the robot counts in its group's shared
            quantities (centroid, mean repulsion, veer decision); ``None``:
            the controlled robots.
        avoidance: (n,) share of ORCA avoidance a scripted robot takes against
            the robot (0.5: it reciprocates, 1: it does not react, 0: it is
            left out of ORCA); ``None``: 0.5 for controlled robots, 1 for
            learners.
        nav: Routes around the map's obstacles
            (:class:`segswarm.sim.routes.Navigator`): the goal directions of
            :func:`goal_directions` follow them; ``None`` (the empty map):
            straight lines to the goals.
        speeds: (n,) each robot's speed limit, m/s, where groups differ
            (``SegregationConfig.group_speeds``); ``None``: ``speed`` for all.
        radii: (n,) each robot's disc radius, m, where groups differ
            (``group_radii``); ``None``: ``robot_radius`` for all.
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
    flock_mate: np.ndarray | None = None
    flock_rival: np.ndarray | None = None
    group_member: np.ndarray | None = None
    avoidance: np.ndarray | None = None
    nav: Navigator | None = None
    speeds: np.ndarray | None = None
    radii: np.ndarray | None = None

    @property
    def robot_speeds(self) -> float | np.ndarray:
        """Each robot's speed limit: ``speeds``, or the scalar ``speed``."""
        return self.speed if self.speeds is None else self.speeds

    @property
    def robot_radii(self) -> float | np.ndarray:
        """Each robot's disc radius: ``radii``, or the scalar ``robot_radius``."""
        return self.robot_radius if self.radii is None else self.radii


# How the scripted robots treat a learner's robot (``SegregationConfig`` fields).
#: ``learner_avoidance``: the share of ORCA avoidance scripted robots take
#: against a learner: all of it, half (as between scripted robots), none.
LEARNER_AVOIDANCE = {"full": 1.0, "reciprocal": 0.5, "none": 0.0}
#: ``learner_in_group``: "local" (in its mates' neighbour terms, not in the
#: group's shared quantities), "full" (in both), "none" (in neither).
LEARNER_IN_GROUP = ("local", "full", "none")
#: ``learner_in_others``: other groups count it as a member of its group
#: ("member") or leave it out of their flocking terms ("none").
LEARNER_IN_OTHERS = ("member", "none")


class LearnerTerms(TypedDict, total=False):
    """The :class:`SwarmView` fields :func:`learner_terms` may set."""

    flock_mate: np.ndarray
    flock_rival: np.ndarray
    group_member: np.ndarray
    avoidance: np.ndarray


def learner_terms(
    controlled: np.ndarray,
    avoidance: str = "full",
    in_group: str = "local",
    in_others: str = "member",
) -> LearnerTerms:
    """:class:`SwarmView` fields for the learners' treatment (module doc).

    The robots not ``controlled`` are the learners'. Only fields that differ
    from what the view's ``None`` stands for are returned, so the defaults
    return ``{}`` and the policies run exactly as before the switches existed.
    """
    out: LearnerTerms = {}
    if in_group == "none":
        out["flock_mate"] = controlled.copy()
    if in_group == "full":
        out["group_member"] = np.ones_like(controlled)
    if in_others == "none":
        out["flock_rival"] = controlled.copy()
    if avoidance != "full":
        out["avoidance"] = np.where(controlled, 0.5, LEARNER_AVOIDANCE[avoidance])
    return out


def _avoidance(view: SwarmView) -> np.ndarray:
    if view.avoidance is not None:
        return view.avoidance
    return np.where(view.controlled, 0.5, 1.0)


def flock_neighbors(view: SwarmView) -> np.ndarray:
    """(n, k) the knn lists with the robots a policy's flocking ignores as -1.

    Entry j of robot i is kept if j is i's group-mate counted by mates
    (``flock_mate``) or another group's robot counted by others
    (``flock_rival``); with both ``None`` this is ``view.neighbors.knn`` itself.
    """
    knn = view.neighbors.knn
    if view.flock_mate is None and view.flock_rival is None:
        return knn
    n = view.groups.shape[0]
    mate = view.flock_mate if view.flock_mate is not None else np.ones(n, bool)
    rival = view.flock_rival if view.flock_rival is not None else np.ones(n, bool)
    nb = np.maximum(knn, 0)
    same = view.groups[nb] == view.groups[:, None]
    seen = np.where(same, mate[nb], rival[nb])
    return np.where((knn >= 0) & seen, knn, -1)


def group_members(view: SwarmView) -> np.ndarray:
    """(n,) bool, the robots in their group's shared quantities (``group_member``)."""
    if view.group_member is not None:
        return view.group_member
    return view.controlled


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
    """Unit vectors to each robot's goal and the distances, (n, 2) and (n,).

    On a map with obstacles (``view.nav``), the direction of the route to the
    goal and its length.
    """
    if view.nav is not None:
        return view.nav.directions(view.positions, view.groups)
    to_goal = view.goals[view.groups] - view.positions
    dist = np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
    unit = to_goal / np.maximum(dist, 1e-12)[:, None]
    return unit, dist


def arrival_velocity(
    direction: np.ndarray,
    goal_unit: np.ndarray,
    goal_dist: np.ndarray,
    speed: float | np.ndarray,
    arrival_radius: float,
) -> np.ndarray:
    """Preferred velocity with arrival at the goal.

    Inside ``arrival_radius`` head straight to the goal, slowing linearly to a stop
    on it; elsewhere ``speed * direction`` (direction clipped to norm 1).
    ``speed``: scalar or (n,) per robot.
    """
    if np.ndim(speed):
        speed = np.asarray(speed, dtype=np.float64)
        v = speed[:, None] * clip_norm(direction)
    else:
        v = speed * clip_norm(direction)
    inside = goal_dist < arrival_radius
    slow = goal_unit * (speed * goal_dist / arrival_radius)[:, None]
    return np.where(inside[:, None], slow, v)


def orca_responsibility(view: SwarmView) -> np.ndarray:
    """(n, k) share of avoidance each robot takes against each knn neighbour.

    A scripted robot takes ``avoidance[j]`` against neighbour j: by default
    half against scripted robots (they reciprocate) and all of it against
    learners (which follow their own policy and do not avoid). The rows of the
    learners' robots (used only where a scripted policy drives a learner's
    seat, as the ceiling does) take against scripted robots what those leave
    to them, at least half, and all of it against other learners.
    """
    knn = view.neighbors.knn
    nb = np.maximum(knn, 0)
    share = _avoidance(view)
    nb_controlled = view.controlled[nb]
    seat = np.where(nb_controlled, np.maximum(0.5, 1.0 - share)[:, None], 1.0)
    return np.where(view.controlled[:, None], share[nb], seat)


def orca_neighbors(view: SwarmView) -> np.ndarray:
    """(n, k) the knn lists without the robots scripted robots leave out of ORCA.

    A scripted robot drops neighbour j when ``avoidance[j]`` is 0; without
    such robots this is ``view.neighbors.knn`` itself.
    """
    knn = view.neighbors.knn
    share = _avoidance(view)
    if not (share == 0.0).any():
        return knn
    drop = view.controlled[:, None] & (share[np.maximum(knn, 0)] == 0.0)
    return np.where(drop, -1, knn)


OBSTACLE_HORIZON = 1.0
"""Time horizon of the static obstacles' ORCA half-planes, s (RVO2's
``timeHorizonObst``): shorter than the robots' so that robots may move along
walls and through passages, long enough to stop at the speed limit."""


def orca_step(
    view: SwarmView, pref: np.ndarray, tau: float, margin: float
) -> np.ndarray:
    """Make preferred velocities collision-free with ORCA (learners as obstacles).

    On a map (``view.nav``), the static obstacles within reach join every
    robot's half-planes (:func:`segswarm.policies.orca.obstacle_half_planes`,
    time horizon :data:`OBSTACLE_HORIZON`).
    """
    if view.nav is None:
        n = view.positions.shape[0]
        return swarm_velocities(
            view.positions,
            view.velocities,
            pref,
            orca_neighbors(view),
            per_robot(view.robot_radii + margin, n, "radius"),
            per_robot(view.robot_speeds, n, "max_speed"),
            float(tau),
            float(view.dt),
            orca_responsibility(view),
        )
    radius = view.robot_radii + margin
    top = view.speed if view.speeds is None else float(view.speeds.max())
    reach = top * OBSTACLE_HORIZON + top * view.dt
    obstacles = padded_gaps(view.positions, radius, view.nav.grid.map, reach)
    return orca_velocities(
        view.positions,
        view.velocities,
        pref,
        orca_neighbors(view),
        view.robot_radii + margin,
        view.robot_speeds,
        tau,
        view.dt,
        orca_responsibility(view),
        obstacles=obstacles,
        obstacle_horizon=OBSTACLE_HORIZON,
    )
