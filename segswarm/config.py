"""Frozen, validated configuration of the segregated-navigation task.

Every constant of the task specification is a field of :class:`SegregationConfig`
with its default. The config is validated once, in ``__post_init__``: a bad value
raises :class:`ValueError` (or :class:`TypeError` for a wrong type) whose message
names the field and its valid range. Unknown keys passed to :meth:`from_kwargs`
are an error that names the nearest valid key.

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
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from segswarm._validate import (
    check_choice,
    check_float,
    check_int,
    check_map_name,
    check_type,
    reject_unknown,
)
from segswarm.actions import ACTION_SETS, action_count
from segswarm.policies import POLICIES
from segswarm.policies.base import (
    LEARNER_AVOIDANCE,
    LEARNER_IN_GROUP,
    LEARNER_IN_OTHERS,
)
from segswarm.sim.maps import BUILTIN_MAPS, resolve_map

LAYOUTS = ("circle", "line")
SENSING = ("local", "global")
OBSERVATIONS = ("paper", "paper+goal", "paper+obstacles", "paper+goal+obstacles")
LEARNER_PLACEMENTS = ("random", "one-per-group", "one-group")
FINISHED_AGENTS = ("leave", "stay")
GOAL_DIRECTIONS = ("route", "straight")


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
        """

        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("n_groups", check_int("n_groups", self.n_groups, 1, 64))
        put(
            "robots_per_group",
            check_int("robots_per_group", self.robots_per_group, 2, 100_000),
        )
        n = self.n_robots
        put("n_learners", self._checked_n_learners(n))
        k = self.num_learners
        if self.learner_groups is not None:
            put("learner_groups", self._checked_learner_groups(k))
        put(
            "learner_placement",
            check_choice(
                "learner_placement", self.learner_placement, LEARNER_PLACEMENTS
            ),
        )
        if self.learner_placement == "one-group" and k > self.robots_per_group:
            raise ValueError(
                f"learner_placement 'one-group' needs n_learners <= robots_per_group"
                f"={self.robots_per_group}: got {k}"
            )
        put(
            "finished_agents",
            check_choice("finished_agents", self.finished_agents, FINISHED_AGENTS),
        )
        put("robot_radius", check_float("robot_radius", self.robot_radius, 0.0, 10.0))
        if self.group_radii is not None:
            put("group_radii", self._checked_per_group("group_radii", 10.0))
        # The largest disc bounds what must fit (sensing, spacing), the
        # smallest what may tunnel (one name for messages: the field's own).
        big, big_name = self.max_robot_radius, "robot_radius"
        small, small_name = self.min_robot_radius, "robot_radius"
        if self.group_radii is not None:
            big_name, small_name = "max(group_radii)", "min(group_radii)"
        put("r2", check_float("r2", self.r2, 0.0, 1e4))
        put("r1", check_float("r1", self.r1, 0.0, None))
        if self.r1 >= self.r2:
            raise ValueError(f"r1 must be in (0, r2={self.r2}): got {self.r1}")
        if self.r1 <= 2 * big:
            raise ValueError(
                f"r1 must be > 2*{big_name}={2 * big:g} (a touching "
                f"neighbour must be sensed in sigma_1): got {self.r1}"
            )
        put("n_sectors", check_int("n_sectors", self.n_sectors, 1, 360))
        put("speed", check_float("speed", self.speed, 0.0, 1e3))
        if self.group_speeds is not None:
            put("group_speeds", self._checked_per_group("group_speeds", 1e3))
        fast, fast_name = self.max_speed, "speed"
        if self.group_speeds is not None:
            fast_name = "max(group_speeds)"
        put("dt", check_float("dt", self.dt, 0.0, 10.0))
        put("substeps", check_int("substeps", self.substeps, 1, 1000))
        if fast * self.dt / self.substeps > 0.5 * small + 1e-12:
            # inf for a robot_radius so small that the ratio overflows.
            needed = fast * self.dt / (0.5 * small)
            fix = (
                f"raise substeps to at least {math.ceil(needed)}"
                if needed <= 1000
                else "more substeps than their maximum 1000 would be needed: "
                f"lower {fast_name}*dt or raise {small_name}"
            )
            raise ValueError(
                f"substeps must make {fast_name}*dt/substeps <= {small_name}/2 "
                "(no tunnelling):"
                f" {fast_name}*dt/substeps = {fast * self.dt / self.substeps:g} > "
                f"{0.5 * small:g}; {fix}"
            )
        put("layout", check_choice("layout", self.layout, LAYOUTS))
        if self.spawn_radius is not None:
            put(
                "spawn_radius",
                check_float("spawn_radius", self.spawn_radius, 0.0, 1e5),
            )
        put(
            "spawn_spacing",
            check_float(
                "spawn_spacing",
                self.spawn_spacing,
                2 * big,
                1e3,
                low_open=False,
                low_name=f"2*{big_name}",
            ),
        )
        put("max_steps", check_int("max_steps", self.max_steps, 1, 10_000_000))
        put("reward_scale", check_float("reward_scale", self.reward_scale, 0.0, 1e9))
        put("sensing", check_choice("sensing", self.sensing, SENSING))
        put("observation", check_choice("observation", self.observation, OBSERVATIONS))
        put(
            "scripted_policy",
            check_choice(
                "scripted_policy", self.scripted_policy, tuple(sorted(POLICIES))
            ),
        )
        put("max_neighbors", check_int("max_neighbors", self.max_neighbors, 1, 1000))
        put(
            "collision_slop",
            check_float(
                "collision_slop",
                self.collision_slop,
                0.0,
                small,
                low_open=False,
                high_name=small_name,
            ),
        )
        put(
            "segregation_sample",
            check_int("segregation_sample", self.segregation_sample, 2, 10**7),
        )
        put("policy_params", self._checked_policy_params())
        put(
            "learner_avoidance",
            check_choice(
                "learner_avoidance", self.learner_avoidance, tuple(LEARNER_AVOIDANCE)
            ),
        )
        put(
            "learner_in_group",
            check_choice("learner_in_group", self.learner_in_group, LEARNER_IN_GROUP),
        )
        put(
            "learner_in_others",
            check_choice(
                "learner_in_others", self.learner_in_others, LEARNER_IN_OTHERS
            ),
        )
        put("action_set", check_choice("action_set", self.action_set, ACTION_SETS))
        self._check_teammates()
        put("map", check_map_name("map", self.map, BUILTIN_MAPS))
        put(
            "goal_direction",
            check_choice("goal_direction", self.goal_direction, GOAL_DIRECTIONS),
        )
        if self.map != "empty":
            try:
                resolve_map(self)
            except ValueError as exc:
                raise ValueError(f"map={self.map!r}: {exc}") from None

    def _checked_n_learners(self, n: int) -> int | Literal["all"]:
        valid = f"an int in [0, {n}] or 'all'"
        if isinstance(self.n_learners, str):
            if self.n_learners != "all":
                raise ValueError(f"n_learners must be {valid}: got {self.n_learners!r}")
            return "all"
        check_type("n_learners", self.n_learners, (int,), valid)
        return check_int("n_learners", self.n_learners, 0, n)

    def _checked_per_group(self, name: str, high: float) -> tuple[float, ...]:
        """``group_speeds`` / ``group_radii``: one float in (0, high] per group."""
        vals: Any = getattr(self, name)
        if isinstance(vals, np.ndarray):
            vals = vals.tolist() if vals.ndim == 1 else vals
        check_type(
            name, vals, (tuple, list), "a tuple of floats (one per group) or None"
        )
        if len(vals) != self.n_groups:
            raise ValueError(
                f"{name} must have one entry per group (n_groups={self.n_groups}): "
                f"got {len(vals)}"
            )
        return tuple(
            check_float(f"{name}[{g}]", v, 0.0, high) for g, v in enumerate(vals)
        )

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

    def _checked_learner_groups(self, k: int) -> tuple[int, ...]:
        lg: Any = self.learner_groups
        if isinstance(lg, np.ndarray):
            lg = lg.tolist() if lg.ndim == 1 else lg
        # A list or tuple (an empty one when there are no learners); a string
        # is a sequence too, but never of groups.
        check_type(
            "learner_groups",
            lg,
            (tuple, list),
            "a tuple of ints (one group per learner) or None",
        )
        if len(lg) != k:
            raise ValueError(
                f"learner_groups must have one entry per learner ({k}): got {len(lg)}"
            )
        out = tuple(
            check_int(f"learner_groups[{i}]", g, 0, self.n_groups - 1)
            for i, g in enumerate(lg)
        )
        for g in sorted(set(out)):
            if out.count(g) > self.robots_per_group:
                raise ValueError(
                    f"learner_groups pins {out.count(g)} learners to group {g}, "
                    f"which has only robots_per_group={self.robots_per_group}"
                )
        return out

    def _checked_policy_params(self) -> dict[str, Any]:
        params = self.policy_params
        check_type(
            "policy_params",
            params,
            (Mapping,),
            "a mapping of parameter names to values",
        )
        for key in params:
            if not isinstance(key, str):
                raise TypeError(f"policy_params keys must be str: got {key!r}")
        # Build the policy config now so a bad policy parameter fails here.
        try:
            policy = self.policy_config()
        except (TypeError, ValueError) as exc:
            raise type(exc)(
                f"policy_params of {self.scripted_policy!r}: {exc}"
            ) from None
        # The policy config's own validated (plain Python) values, in a dict of
        # our own: mutating the caller's mapping later changes nothing here.
        return {key: getattr(policy, key) for key in params}

    def __hash__(self) -> int:
        """Hash of every field (``policy_params`` by its sorted items)."""
        return hash(
            tuple(
                tuple(sorted(v.items())) if isinstance(v, Mapping) else v
                for v in (getattr(self, f.name) for f in dataclasses.fields(self))
            )
        )

    def _check_teammates(self) -> None:
        mates = self.teammates
        if isinstance(mates, list):
            mates = tuple(mates)
            object.__setattr__(self, "teammates", mates)
        check_type("teammates", mates, (tuple,), "a tuple of policy names")
        for name in mates:
            check_choice("teammates[i]", name, tuple(sorted(POLICIES)))
        if len(set(mates)) != len(mates):
            raise ValueError(f"teammates must not repeat a name: got {mates}")
        if mates and (self.scripted_policy != "fl-orca" or self.policy_params):
            raise ValueError(
                "teammates draws each episode's scripted policy: leave "
                "scripted_policy and policy_params at their defaults "
                f"(got {self.scripted_policy!r}, {dict(self.policy_params)!r})"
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
