"""Frozen, validated configuration of the segregated-navigation task.

Every constant of the task specification is a field of :class:`SegregationConfig`
with its default. The config is validated once, in ``__post_init__``: a bad value
raises :class:`ValueError` (or :class:`TypeError` for a wrong type) whose message
names the field and its valid range. Unknown keys passed to :meth:`from_kwargs`
are an error that names the nearest valid key.

This module defines the fields, their documentation and what is derived from
them; the rules each field's value must keep, and the tuples of valid choices
(:data:`OBSERVATIONS`, :data:`LAYOUTS`...; importable from here), are in
:mod:`segswarm._config_rules`.

Example:
    >>> from segswarm.config import SegregationConfig
    >>> cfg = SegregationConfig(n_groups=8, robots_per_group=10)
    >>> cfg.n_robots
    80
    >>> SegregationConfig(r1=2.0)
    Traceback (most recent call last):
    ...
    ValueError: r1 must be in (0, r2=1.5): got 2.0
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from segswarm._config_rules import (
    FINISHED_AGENTS,
    GOAL_DIRECTIONS,
    LAYOUTS,
    LEARNER_PLACEMENTS,
    OBSERVATIONS,
    SENSING,
    check_fields,
)
from segswarm._validate import reject_unknown
from segswarm.actions import action_count
from segswarm.policies import POLICIES


@dataclass(frozen=True)
class SegregationConfig:
    """Every constant of the segregated-navigation task, with its default.

    Attributes:
        n_groups: Number of groups m (>= 1).
        robots_per_group: Robots in each group, the paper's "r" (>= 2).
        n_learners: Learning robots (PettingZoo agents): 0 runs a purely scripted
            swarm, ``"all"`` makes every robot a learner.
        learner_groups: Optional groups the learners are pinned to, one per learner
            (else a random group per learner, as in the paper).
        learner_placement: How learners pick groups when ``learner_groups`` is
            unset: ``"random"`` (the paper), ``"one-per-group"`` (learner i in group
            i mod m), ``"one-group"`` (all learners in one random group).
        finished_agents: What a learner that finished before the others becomes:
            ``"leave"`` (PettingZoo's convention: it leaves ``env.agents``) or
            ``"stay"`` (a fixed agent count: it stays in ``env.agents`` and in
            every step's dicts, frozen -- its last observation, reward 0, its
            done flag held, its actions ignored -- with ``infos[a]["active"]``
            0). Either way its robot continues under the scripted policy, so
            both modes produce the same trajectories.
        robot_radius: Robot disc radius, m.
        r1: Radius of the inner sensing disc sigma_1, m.
        r2: Outer radius of the sensing ring sigma_2, m (also the "lost" radius).
        n_sectors: Angular sectors q of each sensing region (global frame).
        speed: Constant speed w of every robot, m/s (the reference speed when
            ``group_speeds`` is set).
        dt: Control period, s.
        substeps: Physics (pymunk) steps per control step.
        layout: Spawn layout, ``"circle"`` or ``"line"``.
        spawn_radius: Radius of the circle of group centres, m; ``None`` derives it
            from the group sizes (at least 4 m).
        spawn_spacing: Minimum centre-to-centre distance of robots at spawn, m.
        max_steps: Truncation horizon, also omega of the shaping reward.
        reward_scale: r, the terminal reward magnitude.
        sensing: ``"local"`` (sigma_1/sigma_2 discs) or ``"global"`` (every robot).
        observation: ``"paper"`` (2q sector counts) or ``"paper+goal"`` (plus the
            unit vector to the goal and the distance to it); either with
            ``"+obstacles"`` (``"paper+obstacles"``, ``"paper+goal+obstacles"``)
            appends q values in [0, 1]: per sector, the nearest obstacle
            within r2, as a fraction of r2 (1: none;
            :func:`segswarm.sim.obstacles.sector_obstacle_distance`).
        scripted_policy: Name of the policy the non-learning robots run.
        max_neighbors: Neighbours (nearest first, within r2) the scripted policy
            and ORCA consider.
        collision_slop: pymunk's allowed overlap, m (pymunk's default 0.1 equals a
            robot radius, far too loose to count contacts).
        segregation_sample: Most robots per group used for ``swarm_segregated``
            in infos. The test needs all n^2 distances; groups larger than this
            are represented by a fixed random subsample drawn at reset (exact for
            every paper setup, which has at most 25 robots per group).
        policy_params: Parameters of the scripted policy's own config (e.g.
            ``{"orca_tau": 2.0}`` for FL-ORCA); unknown keys are an error.
        learner_avoidance: The share of ORCA avoidance scripted robots take
            against a learner's robot: ``"full"`` (all of it: the learner is an
            obstacle that does not react), ``"reciprocal"`` (half, as between
            scripted robots) or ``"none"`` (they leave it out of ORCA: only
            the physics stops them).
        learner_in_group: How the learner's own group counts it in its
            flocking: ``"local"`` (in its mates' neighbour terms -- cohesion,
            alignment, leaders, free view -- but not in the group's shared
            quantities: the segswarm variant's centroid, mean repulsion and
            veer decision), ``"full"`` (in both: the group waits for it) or
            ``"none"`` (in neither: its mates flock as if it were not there).
        learner_in_others: How other groups count the learner in their
            flocking: ``"member"`` (as a robot of its group: repulsion,
            separation, conflict and other-ahead flags) or ``"none"`` (not at
            all; ORCA still avoids it as ``learner_avoidance`` says).
        action_set: The learners' actions: ``"sectors+goal"`` (q sector
            directions and action q straight to the goal), ``"sectors"`` (the
            q directions of the paper's eq. 3 only) or ``"sectors+stay"`` (the
            q directions and action q: stand still).
        teammates: Registered scripted-policy names; when given, each episode's
            scripted robots run one of them, drawn uniformly by the env's
            generator at reset after the scene (``scripted_policy`` and
            ``policy_params`` must then keep their defaults). Empty: every
            episode runs ``scripted_policy``.
        map: The static obstacles: a built-in map (``"empty"``, the default
            and segswarm 0.1's world, ``"doorway"``, ``"corridor"``,
            ``"pillars"``, ``"cross"``) or the path of a JSON map file
            (:mod:`segswarm.sim.maps`, ``docs/maps.md``). Maps other than
            ``"empty"`` and ``"pillars"`` place the groups' starts and goals
            themselves (``layout`` is then unused).
        goal_direction: Where a learner's goal lies for action q and for the
            ``"+goal"`` observation: ``"route"`` (the default: along the map's
            precomputed route around its obstacles, with the route's cost --
            the planning field's distance, weighted up near walls -- as the
            distance; the direction the scripted robots are pulled in) or
            ``"straight"`` (the straight line, into a wall if one is in the
            way). The same on the empty map, where the route is the straight
            line. The shaping reward and ``distance_to_goal`` stay straight-line.
        group_speeds: Heterogeneous robots: each group's speed, m/s, one per
            group (``None``: every robot moves at ``speed``). A learner moves
            at its group's speed; the scripted policies prefer and ORCA caps
            each robot at its own.
        group_radii: Heterogeneous robots: each group's disc radius, m, one
            per group (``None``: every robot has ``robot_radius``). Physics,
            contacts, ORCA (its obstacle half-planes too), reset positions
            on a map and rendering use each robot's own; spawn spacing and
            ``r1`` are checked against the largest, tunnelling and
            ``collision_slop`` against the smallest. On a map, the built-in
            maps are scaled for the largest robot, and the map's checks
            (spawn discs and goals clear of obstacles, every goal reachable)
            and its route planning are for the largest robot: every group
            follows a route all robots fit through. A map the largest robot
            cannot cross is refused, naming ``max(group_radii)``.
    """

    n_groups: int = 2
    robots_per_group: int = 5
    n_learners: int | Literal["all"] = 1
    learner_groups: tuple[int, ...] | None = None
    learner_placement: str = "random"
    finished_agents: str = "leave"
    robot_radius: float = 0.1
    r1: float = 0.5
    r2: float = 1.5
    n_sectors: int = 8
    speed: float = 1.0
    dt: float = 0.1
    substeps: int = 2
    layout: str = "circle"
    spawn_radius: float | None = None
    spawn_spacing: float = 0.3
    max_steps: int = 1000
    reward_scale: float = 1.0
    sensing: str = "local"
    observation: str = "paper"
    scripted_policy: str = "fl-orca"
    max_neighbors: int = 10
    collision_slop: float = 1e-3
    segregation_sample: int = 64
    policy_params: Mapping[str, Any] = field(default_factory=dict)
    learner_avoidance: str = "full"
    learner_in_group: str = "local"
    learner_in_others: str = "member"
    action_set: str = "sectors+goal"
    teammates: tuple[str, ...] = ()
    map: str = "empty"
    goal_direction: str = "route"
    group_speeds: tuple[float, ...] | None = None
    group_radii: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        """Validate every field; raise naming the field and its valid range.

        numpy integer and floating scalars are accepted where an int or a float
        is, and every field is stored as a plain Python value (so equality,
        hashing, ``repr`` and JSON do not depend on how a value was spelt).
        The rules are :func:`segswarm._config_rules.check_fields`.
        """
        check_fields(self)

    @property
    def speeds_by_group(self) -> tuple[float, ...]:
        """Each group's speed: ``group_speeds``, or ``speed`` for every group."""
        if self.group_speeds is None:
            return (self.speed,) * self.n_groups
        return self.group_speeds

    @property
    def radii_by_group(self) -> tuple[float, ...]:
        """Each group's disc radius: ``group_radii``, or ``robot_radius``."""
        if self.group_radii is None:
            return (self.robot_radius,) * self.n_groups
        return self.group_radii

    @property
    def max_speed(self) -> float:
        """The fastest robot's speed (``speed`` without ``group_speeds``)."""
        return self.speed if self.group_speeds is None else max(self.group_speeds)

    @property
    def max_robot_radius(self) -> float:
        """The largest disc radius (``robot_radius`` without ``group_radii``)."""
        return self.robot_radius if self.group_radii is None else max(self.group_radii)

    @property
    def min_robot_radius(self) -> float:
        """The smallest disc radius (``robot_radius`` without ``group_radii``)."""
        return self.robot_radius if self.group_radii is None else min(self.group_radii)

    @property
    def heterogeneous(self) -> bool:
        """Groups differ in speed or radius (``group_speeds`` / ``group_radii``)."""
        return self.group_speeds is not None or self.group_radii is not None

    def __hash__(self) -> int:
        """Hash of every field (``policy_params`` by its sorted items)."""
        return hash(
            tuple(
                tuple(sorted(v.items())) if isinstance(v, Mapping) else v
                for v in (getattr(self, f.name) for f in dataclasses.fields(self))
            )
        )

    @classmethod
    def resolve(
        cls, config: SegregationConfig | None, overrides: Mapping[str, Any]
    ) -> SegregationConfig:
        """``config`` (default: all defaults) with ``overrides`` applied, validated."""
        if config is not None and not isinstance(config, SegregationConfig):
            got = type(config).__name__
            raise TypeError(f"config must be a SegregationConfig or None: got {got}")
        if config is None:
            return cls.from_kwargs(**overrides)
        return config.replace(**overrides) if overrides else config

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> SegregationConfig:
        """Build a config, rejecting unknown keys with the nearest valid one."""
        reject_unknown(cls, kwargs)
        return cls(**kwargs)

    def replace(self, **changes: Any) -> SegregationConfig:
        """Return a validated copy with ``changes`` applied."""
        reject_unknown(type(self), changes)
        return dataclasses.replace(self, **changes)

    def policy_config(self) -> Any:
        """The scripted policy's own config, built from ``policy_params``."""
        return POLICIES[self.scripted_policy].config_cls.from_kwargs(
            **dict(self.policy_params)
        )

    @property
    def n_robots(self) -> int:
        """Total robots n = n_groups * robots_per_group."""
        return self.n_groups * self.robots_per_group

    @property
    def num_learners(self) -> int:
        """Number of learning robots (``"all"`` resolved to n)."""
        return self.n_robots if self.n_learners == "all" else int(self.n_learners)

    @property
    def n_actions(self) -> int:
        """Size of the learners' Discrete action space (``action_set``)."""
        return action_count(self.n_sectors, self.action_set)

    @property
    def obs_size(self) -> int:
        """Length of one learner's observation vector."""
        goal = 3 if "+goal" in self.observation else 0
        obstacles = self.n_sectors if self.observation.endswith("+obstacles") else 0
        return 2 * self.n_sectors + goal + obstacles


__all__ = [
    "FINISHED_AGENTS",
    "GOAL_DIRECTIONS",
    "LAYOUTS",
    "LEARNER_PLACEMENTS",
    "OBSERVATIONS",
    "SENSING",
    "SegregationConfig",
]
