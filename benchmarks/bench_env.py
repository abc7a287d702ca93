"""Full env-step throughput with a per-stage breakdown and the bare-pymunk floor.

    python -m benchmarks.bench_env --sizes 10r×8g,25r×8g --steps 500 --json bench.json
    python -m benchmarks.bench_env --sizes 10r×8g --maps empty,pillars

``--maps`` runs every size on each map (a built-in name or a map file).

Each size runs one learner (random actions) among the FL-ORCA swarm; the episode
restarts whenever it ends (reset time is excluded); the best of ``--repeat`` runs
is reported. The floor: copies of the env's own pymunk space taken at five
points of the run (same bodies, positions, last velocities, slop, substeps),
stepped bare, averaged: what any pymunk-based env pays.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

import numpy as np

import segswarm
from segswarm.env import STAGES
from segswarm.files import atomic_write_json
from segswarm.setups import GROUPS_ROBOTS, format_setup, parse_setup


def bench_size(
    groups: int,
    robots: int,
    steps: int,
    policy: str,
    repeat: int = 1,
    world_map: str = "empty",
) -> dict[str, Any]:
    """Best of ``repeat`` timed runs (the least disturbed by other load)."""
    runs = [
        _bench_once(groups, robots, steps, policy, world_map) for _ in range(repeat)
    ]
    return min(runs, key=lambda row: row["us_per_step"])


def _bench_once(
    groups: int, robots: int, steps: int, policy: str, world_map: str = "empty"
) -> dict[str, Any]:
    env = segswarm.parallel_env(
        n_groups=groups,
        robots_per_group=robots,
        scripted_policy=policy,
        max_steps=10**6,
        map=world_map,
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):  # warm-up: numba kernels compile (or load) on first use
        env.step(dict.fromkeys(env.agents, env.config.n_sectors))
    env.reset(seed=0)
    env.stage_seconds = dict.fromkeys(STAGES, 0.0)
    busy = 0.0
    spaces = []
    for t in range(steps):
        if env.episode_over:
            env.reset()
        acts = {a: int(rng.integers(env.config.n_sectors + 1)) for a in env.agents}
        t0 = time.perf_counter()
        env.step(acts)
        busy += time.perf_counter() - t0
        if t % max(1, steps // 5) == 0:
            spaces.append(env._require_world().space.copy())
    n = groups * robots
    stages = {k: 1e6 * v / steps for k, v in env.stage_seconds.items()}
    floor = float(np.mean([bare_pymunk(s, env.config, steps // 5 + 1) for s in spaces]))
    return {
        "groups": groups,
        "robots_per_group": robots,
        "n": n,
        "policy": policy,
        "map": world_map,
        "steps": steps,
        "steps_per_s": steps / busy,
        "robot_steps_per_s": steps * n / busy,
        "us_per_step": 1e6 * busy / steps,
        "stage_us_per_step": stages,
        "pymunk_floor_us_per_step": floor,
        "ratio_to_floor": (1e6 * busy / steps) / floor,
    }


def bare_pymunk(space: Any, cfg: Any, steps: int) -> float:
    """Time bare ``space.step`` calls on a copy of the env's pymunk space.

    Same bodies, positions, velocities (the last commanded ones), slop and
    substeps as the real run, and nothing else: no reads, writes or contact
    queries. This is the floor any pymunk-based env pays per control step.
    """
    h = cfg.dt / cfg.substeps
    t0 = time.perf_counter()
    for _ in range(steps):
        for _ in range(cfg.substeps):
            space.step(h)
    return 1e6 * (time.perf_counter() - t0) / steps


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument(
        "--sizes", default="10r×8g,25r×8g", help="comma list of setups, ROBOTSr×GROUPSg"
    )
    p.add_argument("--steps", type=int, default=500, help="timed steps per size")
    p.add_argument("--policy", default="fl-orca", help="scripted policy")
    p.add_argument("--repeat", type=int, default=3, help="report the best of R runs")
    p.add_argument("--json", default=None, help="write results to this JSON file")
    p.add_argument("--maps", default="empty", help="comma list of maps")
    args = p.parse_args(argv)
    rows = []
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cpus, python {platform.python_version()}"
    )
    hdr = f"{'map':>9} {'setup':>9} {'n':>6} {'steps/s':>9} "
    hdr += f"{'robot-steps/s':>14} {'us/step':>9} "
    hdr += " ".join(f"{s:>12}" for s in STAGES) + f" {'floor us':>9} {'x floor':>8}"
    print(hdr)
    for part in args.sizes.split(","):
        r, g = parse_setup(part, legacy_order=GROUPS_ROBOTS, name="--sizes item")
        for world_map in args.maps.split(","):
            row = bench_size(g, r, args.steps, args.policy, args.repeat, world_map)
            rows.append(row)
            _print_row(world_map, format_setup(r, g), row)
    if args.json:
        atomic_write_json(args.json, {"machine": platform.platform(), "rows": rows})
    return 0


def _print_row(world_map: str, part: str, row: dict[str, Any]) -> None:
    st = " ".join(f"{row['stage_us_per_step'][s]:12.1f}" for s in STAGES)
    print(
        f"{world_map:>9} {part:>9} {row['n']:>6} {row['steps_per_s']:9.1f} "
        f"{row['robot_steps_per_s']:14.0f} {row['us_per_step']:9.1f} {st} "
        f"{row['pymunk_floor_us_per_step']:9.1f} {row['ratio_to_floor']:8.2f}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
