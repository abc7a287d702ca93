"""Batched worlds throughput: robot-steps/s of SegregationVectorEnv.

    python -m benchmarks.bench_vector --worlds 64 --size 10r×8g --steps 200 --procs 2

With ``--procs P`` the worlds are split over P processes (one vector env each),
the way a trainer would use the machine's cores; robot-steps/s is the sum.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numpy as np

from segswarm.files import atomic_write_json
from segswarm.setups import GROUPS_ROBOTS, parse_setup
from segswarm.vector import SegregationVectorEnv


def run(worlds: int, groups: int, robots: int, steps: int, seed: int) -> dict:
    venv = SegregationVectorEnv(worlds, n_groups=groups, robots_per_group=robots)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(3):  # warm-up (kernel compilation / cache load)
        venv.step(rng.integers(0, 9, size=worlds))
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(rng.integers(0, 9, size=worlds))
    dt = time.perf_counter() - t0
    return {
        "worlds": worlds,
        "seconds": dt,
        "steps": steps,
        "robot_steps_per_s": steps * worlds * groups * robots / dt,
    }


def _worker(args: tuple) -> dict:
    return run(*args)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--worlds", type=int, default=64, help="worlds in all")
    p.add_argument("--size", default="10r×8g", help="setup per world, ROBOTSr×GROUPSg")
    p.add_argument("--steps", type=int, default=200, help="timed batched steps")
    p.add_argument(
        "--procs", type=int, default=1, help="processes to split worlds over"
    )
    p.add_argument("--json", default=None, help="write results to this JSON file")
    args = p.parse_args(argv)
    r, g = parse_setup(args.size, legacy_order=GROUPS_ROBOTS, name="--size")
    per = args.worlds // args.procs
    jobs = [(per, g, r, args.steps, 1000 * i) for i in range(args.procs)]
    if args.procs == 1:
        rows = [run(*jobs[0])]
    else:
        with mp.get_context("spawn").Pool(args.procs) as pool:
            rows = pool.map(_worker, jobs)
    total = sum(x["robot_steps_per_s"] for x in rows)
    print(
        f"{args.worlds} worlds x {args.size} over {args.procs} process(es): "
        f"{total:,.0f} robot-steps/s ({total / (g * r * args.worlds):.1f} "
        f"batched steps/s)"
    )
    if args.json:
        atomic_write_json(args.json, {"rows": rows, "robot_steps_per_s": total})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
