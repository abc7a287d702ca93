"""Resident memory over long runs: does the env leak?

    python -m benchmarks.bench_memory --size 8x10 --steps 100000 --every 10000
    python -m benchmarks.bench_memory --size 8x1250 --steps 5000 --every 500

Prints resident set size (RSS, from /proc/self/statm) every ``--every`` steps,
with episodes reset whenever they end (and at least every 1,000 steps).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import segswarm
from segswarm._io import atomic_write_json


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--size", default="8x10", help="GROUPSxROBOTS")
    p.add_argument("--steps", type=int, default=100_000, help="steps in all")
    p.add_argument("--every", type=int, default=10_000, help="report interval")
    p.add_argument("--json", default=None, help="write the samples to this file")
    args = p.parse_args(argv)
    g, r = (int(x) for x in args.size.lower().split("x"))
    env = segswarm.parallel_env(n_groups=g, robots_per_group=r, max_steps=1000)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    samples = [(0, rss_mb())]
    print(f"{args.size}: start RSS {samples[0][1]:.1f} MB")
    t0 = time.perf_counter()
    for t in range(1, args.steps + 1):
        if env.episode_over:
            env.reset()
        env.step({a: int(rng.integers(9)) for a in env.agents})
        if t % args.every == 0:
            samples.append((t, rss_mb()))
            print(
                f"step {t:>7}: RSS {samples[-1][1]:8.1f} MB  "
                f"({t / (time.perf_counter() - t0):.0f} steps/s)",
                flush=True,
            )
    first = samples[1][1] if len(samples) > 1 else samples[0][1]
    print(f"growth after the first interval: {samples[-1][1] - first:+.1f} MB")
    if args.json:
        atomic_write_json(args.json, {"size": args.size, "samples": samples})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
