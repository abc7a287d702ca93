"""How deep robots overlap: two robots driven head-on, and goal-seeking crowds.

    python -m benchmarks.bench_overlap --headon
    python -m benchmarks.bench_overlap --crowd 25r×8g,125r×8g --steps 600

``--headon`` drives two robots straight at each other for every speed/substeps
pair the config accepts (``speed*dt/substeps <= robot_radius/2``, dt = 0.1,
radius 0.1, substeps 1..10), from several starting gaps (so first contact falls at
every phase of a substep), and prints per pair the deepest overlap seen at the end
of any control step, the overlap once they have been pushed together for 2 s, and
whether their order along the line ever swapped (a pass-through).

``--crowd`` runs scripted goal-seeking ORCA robots (no learner) until every group
has arrived or ``--steps`` control steps, at the default speed and at the speed
limit (speed 2.5, substeps 5), and prints the deepest pairwise overlap (from the
positions after each control step) as a fraction of the radius.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import segswarm
from segswarm.setups import GROUPS_ROBOTS, format_setup, parse_setup
from segswarm.sim.world import World

RADIUS = 0.1
DT = 0.1


def headon(
    speed: float, substeps: int, gap: float, steps: int
) -> tuple[float, float, bool]:
    """(deepest overlap, final overlap, swapped) of one head-on run, in radii."""
    half = RADIUS + gap / 2
    w = World(np.array([[-half, 0.0], [half, 0.0]]), RADIUS, 1e-3)
    vel = np.array([[speed, 0.0], [-speed, 0.0]])
    deepest, swapped = 0.0, False
    for _ in range(steps):
        w.step(vel, DT, substeps)
        d = float(np.linalg.norm(w.positions[1] - w.positions[0]))
        deepest = max(deepest, (2 * RADIUS - d) / RADIUS)
        swapped |= bool(w.positions[1, 0] <= w.positions[0, 0])
    return deepest, (2 * RADIUS - d) / RADIUS, swapped


def headon_table() -> float:
    """Print the head-on table; returns the deepest overlap of all pairs."""
    print("substeps  speed   deepest  after 2 s  passed")
    worst = 0.0
    for substeps in range(1, 11):
        limit = RADIUS / 2 * substeps / DT
        speeds = sorted({s for s in (0.1, 0.5, 1.0, 2.5) if s < limit} | {limit})
        for speed in speeds:
            h = DT / substeps
            # Gaps that put first contact at ten phases of a substep, 3 substeps in.
            gaps = (
                2
                * speed
                * h
                * (
                    np.arange(2 * substeps, 3 * substeps)[:, None]
                    + np.linspace(0.01, 0.99, 7)
                ).ravel()
            )
            steps = int(np.ceil(gaps.max() / (2 * speed * DT))) + 20
            runs = [headon(speed, substeps, g, steps) for g in gaps]
            deepest = max(r[0] for r in runs)
            final = max(r[1] for r in runs)
            passed = any(r[2] for r in runs)
            worst = max(worst, deepest)
            print(
                f"{substeps:>8} {speed:6.2f}  {100 * deepest:6.2f}%  "
                f"{100 * final:7.2f}%  {'YES' if passed else 'no'}"
            )
    print(f"deepest overall: {100 * worst:.2f}% of a radius")
    return worst


def deepest_overlap(pos: np.ndarray, radius: float) -> float:
    """Deepest pairwise overlap in radii (0 when nothing touches)."""
    pairs = cKDTree(pos).query_pairs(2 * radius, output_type="ndarray")
    if pairs.shape[0] == 0:
        return 0.0
    d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    return float((2 * radius - d.min()) / radius)


def crowd(
    groups: int, robots: int, steps: int, seed: int, **overrides: Any
) -> dict[str, float]:
    """Deepest overlap and contact statistics of one goal-seeking ORCA episode."""
    env = segswarm.parallel_env(
        n_groups=groups,
        robots_per_group=robots,
        n_learners=0,
        scripted_policy="goal-orca",
        max_steps=steps,
        **overrides,
    )
    env.reset(seed=seed)
    cfg = env.config
    world = env._require_world()
    deepest, t, busy = 0.0, 0, 0.0
    while t < steps:
        t0 = time.perf_counter()
        env.step({})
        busy += time.perf_counter() - t0
        t += 1
        deepest = max(deepest, deepest_overlap(world.positions, cfg.robot_radius))
        if np.all(env._gdist < cfg.r2) or env.episode_over:
            break
    return {
        "deepest": deepest,
        "steps": t,
        "arrived": float(np.all(env._gdist < cfg.r2)),
        "contacts": float(env.collisions_so_far),
        "ms_per_step": 1e3 * busy / t,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--headon", action="store_true", help="the head-on table")
    p.add_argument(
        "--crowd", default="", help="setups ROBOTSr×GROUPSg,... crowds to run"
    )
    p.add_argument("--steps", type=int, default=600, help="crowd step limit")
    p.add_argument("--seeds", type=int, default=1, help="crowd episodes per row")
    args = p.parse_args(argv)
    if args.headon:
        headon_table()
    for size in filter(None, args.crowd.split(",")):
        r, g = parse_setup(size, legacy_order=GROUPS_ROBOTS, name="--crowd")
        rows: tuple[tuple[str, dict[str, Any]], ...] = (
            ("default speed", {}),
            ("speed limit", {"speed": 2.5, "substeps": 5}),
        )
        for label, over in rows:
            for seed in range(args.seeds):
                row = crowd(g, r, args.steps, seed, **over)
                print(
                    f"{format_setup(r, g):>7} {label:<13} seed {seed}: deepest overlap "
                    f"{100 * row['deepest']:6.2f}% of a radius, "
                    f"{row['steps']:.0f} steps, arrived {row['arrived']:.0f}, "
                    f"contact onsets {row['contacts']:.0f}, "
                    f"{row['ms_per_step']:.2f} ms/step",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
