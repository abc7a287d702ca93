"""Scripted-swarm quality report: arrival, segregation, mixing, integrity, contacts.

Runs the purely scripted swarm (``n_learners=0``) over a grid of setups and
summarises, per setup and policy, the swarm-quality metrics (all-pairs and
pairwise segregation, mixing, integrity, contacts: ``docs/policies.md``). An episode
ends when every group has arrived (group mean distance to its goal < r2) or at
``max_steps``; the per-step metrics are averaged over those steps.

Two more measures check that groups still *meet* (the benchmark's learner must
face other groups; a policy that keeps groups apart by never letting them near
each other would defeat it):

* ``exposure``: fraction of robot-steps with another group's robot within r2;
* ``centre_approach``: how close each group's centroid comes to the midpoint of
  its start and goal, over the episode, in units of half the start-goal distance
  (0 = it passes through the crossing point, 1 = it never leaves its start).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from segswarm.config import SegregationConfig
from segswarm.env import SegregationEnv
from segswarm.setups import format_setup
from segswarm.sim.metrics import (
    group_goal_distance,
    integrity,
    mean_group_distances,
    mixing,
    pairwise_segregation,
    segregated_pairs,
)


def run_episode(env: SegregationEnv, seed: int) -> dict[str, Any]:
    """One scripted episode; returns its quality metrics."""
    cfg = env.config
    env.reset(seed=seed)
    m = cfg.n_groups
    arrived_at = np.full(m, -1, dtype=np.int64)
    allpairs, pairwise, mix, integ, expo = [], [], [], [], []
    groups0 = env.groups
    start = _centroids(env.positions, groups0, m)
    mid = 0.5 * (start + env.goals)
    half = np.maximum(0.5 * np.linalg.norm(env.goals - start, axis=1), 1e-9)
    approach = np.full(m, np.inf)
    t0 = time.perf_counter()
    while not env.episode_over:
        env.step({})
        pos, groups, nb = env.positions, env.groups, env.neighbors
        seg = segregated_pairs(mean_group_distances(pos, groups, m))
        allpairs.append(float(seg.all()))
        pairwise.append(pairwise_segregation(seg))
        mix.append(mixing(nb.pairs, groups, cfg.r1))
        integ.append(integrity(nb.pairs, groups))
        other = groups[nb.pairs.i] != groups[nb.pairs.j]
        expo.append(np.unique(nb.pairs.i[other]).shape[0] / groups.shape[0])
        gap = np.linalg.norm(_centroids(pos, groups, m) - mid, axis=1) / half
        approach = np.minimum(approach, gap)
        gd = group_goal_distance(pos, groups, env.goals)
        arrived_at[(arrived_at < 0) & (gd < cfg.r2)] = env.step_count
        if (arrived_at >= 0).all():
            break
    seconds = time.perf_counter() - t0
    steps = env.step_count
    return {
        "steps": steps,
        "arrived_fraction": float((arrived_at >= 0).mean()),
        "all_arrived": bool((arrived_at >= 0).all()),
        "arrival_steps": [int(x) for x in arrived_at if x >= 0],
        "all_pairs_segregated": float(np.mean(allpairs)),
        "pairwise_segregation": float(np.mean(pairwise)),
        "mixing": float(np.mean(mix)),
        "integrity": float(np.mean(integ)),
        "contacts": int(env.collisions_so_far),
        "obstacle_contacts": int(env.obstacle_contacts_so_far),
        "exposure": float(np.mean(expo)) if expo else 0.0,
        "centre_approach": float(np.mean(approach))
        if np.isfinite(approach).all()
        else 1.0,
        "robot_steps": steps * cfg.n_robots,
        "seconds": seconds,
    }


def _centroids(pos: np.ndarray, groups: np.ndarray, m: int) -> np.ndarray:
    counts = np.maximum(np.bincount(groups, minlength=m), 1)[:, None]
    sums = np.stack([np.bincount(groups, pos[:, d], m) for d in range(2)], axis=1)
    return sums / counts


def swarm_report(
    robots: Sequence[int],
    groups: Sequence[int],
    policies: Sequence[str],
    seeds: int,
    max_steps: int = 1000,
    policy_params: dict[str, dict[str, Any]] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    world_map: str = "empty",
) -> list[dict[str, Any]]:
    """One summary row per (policy, groups, robots per group), ``seeds`` episodes.

    ``world_map`` is the config's ``map`` (a built-in name or a map file); rows
    on a map other than ``"empty"`` also count robot-obstacle contacts.
    """
    # Every setup's config first: a bad one fails before any episode runs.
    configs = {
        (policy, m, r): SegregationConfig(
            n_groups=m,
            robots_per_group=r,
            n_learners=0,
            max_steps=max_steps,
            scripted_policy=policy,
            policy_params=(policy_params or {}).get(policy, {}),
            map=world_map,
        )
        for policy in policies
        for m in groups
        for r in robots
    }
    rows = []
    total = len(configs) * seeds
    done = 0
    for policy in policies:
        for m in groups:
            for r in robots:
                env = SegregationEnv(configs[policy, m, r])
                eps = []
                for s in range(seeds):
                    eps.append(run_episode(env, s))
                    done += 1
                    if progress is not None:
                        progress(done, total, "swarm-report")
                row = summarise(policy, m, r, eps)
                if world_map != "empty":
                    row["map"] = world_map
                    row["obstacle_contacts"] = sum(e["obstacle_contacts"] for e in eps)
                rows.append(row)
    return rows


def summarise(policy: str, m: int, r: int, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate episode metrics into one table row."""
    arrival = [s for e in eps for s in e["arrival_steps"]]
    robot_steps = sum(e["robot_steps"] for e in eps)
    contacts = sum(e["contacts"] for e in eps)
    steps = sum(e["steps"] for e in eps)
    secs = sum(e["seconds"] for e in eps)
    return {
        "policy": policy,
        "groups": m,
        "robots_per_group": r,
        "episodes": len(eps),
        "all_groups_arrived": float(np.mean([e["all_arrived"] for e in eps])),
        "groups_arrived": float(np.mean([e["arrived_fraction"] for e in eps])),
        "median_arrival_steps": float(np.median(arrival)) if arrival else float("nan"),
        "all_pairs_segregated": float(
            np.mean([e["all_pairs_segregated"] for e in eps])
        ),
        "pairwise_segregation": float(
            np.mean([e["pairwise_segregation"] for e in eps])
        ),
        "mixing": float(np.mean([e["mixing"] for e in eps])),
        "integrity": float(np.mean([e["integrity"] for e in eps])),
        "exposure": float(np.mean([e["exposure"] for e in eps])),
        "centre_approach": float(np.mean([e["centre_approach"] for e in eps])),
        "contacts": contacts,
        "contacts_per_10k_robot_steps": 1e4 * contacts / max(robot_steps, 1),
        "steps_per_s": steps / max(secs, 1e-9),
    }


# (row key, Markdown header, short terminal header, format, meaning)
COLUMNS = (
    ("policy", "policy", "policy", "{}", "scripted policy"),
    ("setup", "setup", "setup", "{}", "robots per group × groups (10r×3g)"),
    (
        "all_groups_arrived",
        "all arrived",
        "arr",
        "{:.2f}",
        "fraction of episodes in which every group reached its goal",
    ),
    (
        "median_arrival_steps",
        "median steps",
        "steps",
        "{:.0f}",
        "median step at which the last group arrived",
    ),
    (
        "all_pairs_segregated",
        "all-pairs seg",
        "seg",
        "{:.2f}",
        "fraction of steps with all pairs of groups segregated at once",
    ),
    (
        "pairwise_segregation",
        "pairwise seg",
        "pseg",
        "{:.3f}",
        "mean fraction of group pairs segregated per step",
    ),
    (
        "mixing",
        "mixing",
        "mix",
        "{:.3f}",
        "mean share of other-group robots among a robot's r1-neighbours",
    ),
    (
        "integrity",
        "integrity",
        "integ",
        "{:.3f}",
        "mean fraction of robots with a group-mate within r2",
    ),
    (
        "exposure",
        "exposure",
        "expo",
        "{:.2f}",
        "fraction of robot-steps with another group's robot within r2",
    ),
    (
        "centre_approach",
        "centre approach",
        "ctr",
        "{:.2f}",
        "closest approach to the crossing point (0 through it, 1 never left)",
    ),
    ("contacts", "contacts", "cont", "{}", "robot-robot contact onsets, all episodes"),
    (
        "contacts_per_10k_robot_steps",
        "per 10k r-steps",
        "c/10k",
        "{:.2f}",
        "contacts per 10,000 robot-steps",
    ),
    ("steps_per_s", "steps/s", "st/s", "{:.0f}", "env steps per second (speed)"),
)


MAP_COLUMNS = (
    ("map", "map", "map", "{}", "the map (docs/maps.md)"),
    (
        "obstacle_contacts",
        "obstacle contacts",
        "obst",
        "{}",
        "robot-obstacle contact onsets among scripted robots",
    ),
)
"""Columns added when a row ran on a map with obstacles."""


def _cell(row: dict[str, Any], key: str, fmt: str) -> str:
    if key == "setup":
        return format_setup(int(row["robots_per_group"]), int(row["groups"]))
    return fmt.format(row[key])


def _columns(
    rows: list[dict[str, Any]],
) -> tuple[tuple[tuple[str, str, str, str, str], ...], list[dict[str, Any]]]:
    """The table's columns (the map's when a row ran on one) and its rows."""
    if any("map" in row for row in rows):
        rows = [{"map": "empty", "obstacle_contacts": 0, **row} for row in rows]
        return MAP_COLUMNS + COLUMNS, rows
    return COLUMNS, rows


def legend(markdown: bool = False, columns: Any = None) -> str:
    """What each column means, one line each (a Markdown list if ``markdown``)."""
    every = columns or COLUMNS
    cols = [c for c in every if c[0] != "policy"]
    if markdown:
        return "\n".join(f"- **{h}**: {m}" for _, h, _, _, m in cols)
    width = max(len(s) for _, _, s, _, _ in every)
    return "\n".join(f"  {s:<{width}}  {m}" for _, _, s, _, m in cols)


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of report rows, the column legend below it."""
    columns, rows = _columns(rows)
    head = "| " + " | ".join(h for _, h, _, _, _ in columns) + " |"
    sep = "| " + " | ".join("---" for _ in columns) + " |"
    body = [
        "| " + " | ".join(_cell(row, k, f) for k, _, _, f, _ in columns) + " |"
        for row in rows
    ]
    return "\n".join([head, sep, *body, "", legend(markdown=True, columns=columns)])


def format_terminal(rows: list[dict[str, Any]]) -> str:
    """The table as aligned text (short headers, 100 columns), legend below."""
    columns, rows = _columns(rows)
    cells = [[_cell(row, k, f) for k, _, _, f, _ in columns] for row in rows]
    heads = [s for _, _, s, _, _ in columns]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(heads)]

    def line(values: list[str]) -> str:
        first = values[0].ljust(widths[0])
        rest = (v.rjust(w) for v, w in zip(values[1:], widths[1:], strict=True))
        return " ".join([first, *rest]).rstrip()

    return "\n".join(
        [line(heads), *(line(r) for r in cells), "", legend(columns=columns)]
    )
