"""The rules of :class:`segswarm.config.SegregationConfig`'s fields.

:mod:`segswarm.config` defines the fields, their documentation and what is
derived from them; this module holds the values each field may take (the
choice tuples, re-exported by :mod:`segswarm.config`) and
:func:`check_fields`, which the config's ``__post_init__`` calls: every
field's check, and the checks across fields (sensing radii against the robots'
size, substeps against tunnelling, the learners against the groups, the
scripted policy's parameters, the teammates, the map). The generic checks
(an int in a range, a choice...) are :mod:`segswarm._validate`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from segswarm._validate import (
    check_choice,
    check_float,
    check_int,
    check_map_name,
    check_type,
)
from segswarm.actions import ACTION_SETS
from segswarm.policies import POLICIES
from segswarm.policies.base import (
    LEARNER_AVOIDANCE,
    LEARNER_IN_GROUP,
    LEARNER_IN_OTHERS,
)
from segswarm.sim.maps import BUILTIN_MAPS, resolve_map

if TYPE_CHECKING:
    from segswarm.config import SegregationConfig

LAYOUTS = ("circle", "line")
SENSING = ("local", "global")
OBSERVATIONS = ("paper", "paper+goal", "paper+obstacles", "paper+goal+obstacles")
LEARNER_PLACEMENTS = ("random", "one-per-group", "one-group")
FINISHED_AGENTS = ("leave", "stay")
GOAL_DIRECTIONS = ("route", "straight")


def check_fields(cfg: SegregationConfig) -> None:
    """Validate every field of ``cfg``; raise naming the field and its range.

    Each checked value is stored back into the (frozen) ``cfg`` as a plain
    Python value. The fields are checked in order, so a check across fields
    sees the fields it depends on checked already.
    """

    def put(name: str, value: Any) -> None:
        object.__setattr__(cfg, name, value)

    put("n_groups", check_int("n_groups", cfg.n_groups, 1, 64))
    put(
        "robots_per_group",
        check_int("robots_per_group", cfg.robots_per_group, 2, 100_000),
    )
    n = cfg.n_robots
    put("n_learners", _checked_n_learners(cfg, n))
    k = cfg.num_learners
    if cfg.learner_groups is not None:
        put("learner_groups", _checked_learner_groups(cfg, k))
    put(
        "learner_placement",
        check_choice("learner_placement", cfg.learner_placement, LEARNER_PLACEMENTS),
    )
    if cfg.learner_placement == "one-group" and k > cfg.robots_per_group:
        raise ValueError(
            f"learner_placement 'one-group' needs n_learners <= robots_per_group"
            f"={cfg.robots_per_group}: got {k}"
        )
    put(
        "finished_agents",
        check_choice("finished_agents", cfg.finished_agents, FINISHED_AGENTS),
    )
    put("robot_radius", check_float("robot_radius", cfg.robot_radius, 0.0, 10.0))
    if cfg.group_radii is not None:
        put("group_radii", _checked_per_group(cfg, "group_radii", 10.0))
    # The largest disc bounds what must fit (sensing, spacing), the
    # smallest what may tunnel (one name for messages: the field's own).
    big, big_name = cfg.max_robot_radius, "robot_radius"
    small, small_name = cfg.min_robot_radius, "robot_radius"
    if cfg.group_radii is not None:
        big_name, small_name = "max(group_radii)", "min(group_radii)"
    put("r2", check_float("r2", cfg.r2, 0.0, 1e4))
    put("r1", check_float("r1", cfg.r1, 0.0, None))
    if cfg.r1 >= cfg.r2:
        raise ValueError(f"r1 must be in (0, r2={cfg.r2}): got {cfg.r1}")
    if cfg.r1 <= 2 * big:
        raise ValueError(
            f"r1 must be > 2*{big_name}={2 * big:g} (a touching "
            f"neighbour must be sensed in sigma_1): got {cfg.r1}"
        )
    put("n_sectors", check_int("n_sectors", cfg.n_sectors, 1, 360))
    put("speed", check_float("speed", cfg.speed, 0.0, 1e3))
    if cfg.group_speeds is not None:
        put("group_speeds", _checked_per_group(cfg, "group_speeds", 1e3))
    fast, fast_name = cfg.max_speed, "speed"
    if cfg.group_speeds is not None:
        fast_name = "max(group_speeds)"
    put("dt", check_float("dt", cfg.dt, 0.0, 10.0))
    put("substeps", check_int("substeps", cfg.substeps, 1, 1000))
    if fast * cfg.dt / cfg.substeps > 0.5 * small + 1e-12:
        # inf for a robot_radius so small that the ratio overflows.
        needed = fast * cfg.dt / (0.5 * small)
        fix = (
            f"raise substeps to at least {math.ceil(needed)}"
            if needed <= 1000
            else "more substeps than their maximum 1000 would be needed: "
            f"lower {fast_name}*dt or raise {small_name}"
        )
        raise ValueError(
            f"substeps must make {fast_name}*dt/substeps <= {small_name}/2 "
            "(no tunnelling):"
            f" {fast_name}*dt/substeps = {fast * cfg.dt / cfg.substeps:g} > "
            f"{0.5 * small:g}; {fix}"
        )
    put("layout", check_choice("layout", cfg.layout, LAYOUTS))
    if cfg.spawn_radius is not None:
        put(
            "spawn_radius",
            check_float("spawn_radius", cfg.spawn_radius, 0.0, 1e5),
        )
    put(
        "spawn_spacing",
        check_float(
            "spawn_spacing",
            cfg.spawn_spacing,
            2 * big,
            1e3,
            low_open=False,
            low_name=f"2*{big_name}",
        ),
    )
    put("max_steps", check_int("max_steps", cfg.max_steps, 1, 10_000_000))
    put("reward_scale", check_float("reward_scale", cfg.reward_scale, 0.0, 1e9))
    put("sensing", check_choice("sensing", cfg.sensing, SENSING))
    put("observation", check_choice("observation", cfg.observation, OBSERVATIONS))
    put(
        "scripted_policy",
        check_choice("scripted_policy", cfg.scripted_policy, tuple(sorted(POLICIES))),
    )
    put("max_neighbors", check_int("max_neighbors", cfg.max_neighbors, 1, 1000))
    put(
        "collision_slop",
        check_float(
            "collision_slop",
            cfg.collision_slop,
            0.0,
            small,
            low_open=False,
            high_name=small_name,
        ),
    )
    put(
        "segregation_sample",
        check_int("segregation_sample", cfg.segregation_sample, 2, 10**7),
    )
    put("policy_params", _checked_policy_params(cfg))
    put(
        "learner_avoidance",
        check_choice(
            "learner_avoidance", cfg.learner_avoidance, tuple(LEARNER_AVOIDANCE)
        ),
    )
    put(
        "learner_in_group",
        check_choice("learner_in_group", cfg.learner_in_group, LEARNER_IN_GROUP),
    )
    put(
        "learner_in_others",
        check_choice("learner_in_others", cfg.learner_in_others, LEARNER_IN_OTHERS),
    )
    put("action_set", check_choice("action_set", cfg.action_set, ACTION_SETS))
    _check_teammates(cfg)
    put("map", check_map_name("map", cfg.map, BUILTIN_MAPS))
    put(
        "goal_direction",
        check_choice("goal_direction", cfg.goal_direction, GOAL_DIRECTIONS),
    )
    if cfg.map != "empty":
        try:
            resolve_map(cfg)
        except ValueError as exc:
            raise ValueError(f"map={cfg.map!r}: {exc}") from None


def _checked_n_learners(cfg: SegregationConfig, n: int) -> int | Literal["all"]:
    valid = f"an int in [0, {n}] or 'all'"
    if isinstance(cfg.n_learners, str):
        if cfg.n_learners != "all":
            raise ValueError(f"n_learners must be {valid}: got {cfg.n_learners!r}")
        return "all"
    check_type("n_learners", cfg.n_learners, (int,), valid)
    return check_int("n_learners", cfg.n_learners, 0, n)


def _checked_per_group(
    cfg: SegregationConfig, name: str, high: float
) -> tuple[float, ...]:
    """``group_speeds`` / ``group_radii``: one float in (0, high] per group."""
    vals: Any = getattr(cfg, name)
    if isinstance(vals, np.ndarray):
        vals = vals.tolist() if vals.ndim == 1 else vals
    check_type(name, vals, (tuple, list), "a tuple of floats (one per group) or None")
    if len(vals) != cfg.n_groups:
        raise ValueError(
            f"{name} must have one entry per group (n_groups={cfg.n_groups}): "
            f"got {len(vals)}"
        )
    return tuple(check_float(f"{name}[{g}]", v, 0.0, high) for g, v in enumerate(vals))


def _checked_learner_groups(cfg: SegregationConfig, k: int) -> tuple[int, ...]:
    lg: Any = cfg.learner_groups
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
        check_int(f"learner_groups[{i}]", g, 0, cfg.n_groups - 1)
        for i, g in enumerate(lg)
    )
    for g in sorted(set(out)):
        if out.count(g) > cfg.robots_per_group:
            raise ValueError(
                f"learner_groups pins {out.count(g)} learners to group {g}, "
                f"which has only robots_per_group={cfg.robots_per_group}"
            )
    return out


def _checked_policy_params(cfg: SegregationConfig) -> dict[str, Any]:
    params = cfg.policy_params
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
        policy = cfg.policy_config()
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"policy_params of {cfg.scripted_policy!r}: {exc}") from None
    # The policy config's own validated (plain Python) values, in a dict of
    # our own: mutating the caller's mapping later changes nothing here.
    return {key: getattr(policy, key) for key in params}


def _check_teammates(cfg: SegregationConfig) -> None:
    mates = cfg.teammates
    if isinstance(mates, list):
        mates = tuple(mates)
        object.__setattr__(cfg, "teammates", mates)
    check_type("teammates", mates, (tuple,), "a tuple of policy names")
    for name in mates:
        check_choice("teammates[i]", name, tuple(sorted(POLICIES)))
    if len(set(mates)) != len(mates):
        raise ValueError(f"teammates must not repeat a name: got {mates}")
    if mates and (cfg.scripted_policy != "fl-orca" or cfg.policy_params):
        raise ValueError(
            "teammates draws each episode's scripted policy: leave "
            "scripted_policy and policy_params at their defaults "
            f"(got {cfg.scripted_policy!r}, {dict(cfg.policy_params)!r})"
        )
