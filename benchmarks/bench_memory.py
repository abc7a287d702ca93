"""Resident memory over long runs: does the env leak?

    python -m benchmarks.bench_memory --size 10r×8g --steps 100000 --every 10000
    python -m benchmarks.bench_memory --size 1250r×8g --steps 5000 --every 500
    python -m benchmarks.bench_memory --size 10r×8g --resets 10000 --every 1000
    python -m benchmarks.bench_memory --size 1250r×8g --resets 200 --every 20

Prints resident set size (RSS, from /proc/self/statm) every ``--every`` steps,
with episodes reset whenever they end (and at least every 1,000 steps). With
``--resets N`` it runs N short episodes instead (reset, then
``--episode-steps`` steps each), samples every ``--every`` resets and prints the
drift after the first sample (the warm-up: numba kernels, pymunk, caches).
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import os
import time
from typing import ClassVar

import numpy as np

import segswarm
from segswarm.files import atomic_write_json
from segswarm.setups import GROUPS_ROBOTS, parse_setup


class _MallInfo2(ctypes.Structure):
    _fields_: ClassVar = [
        (name, ctypes.c_size_t)
        for name in (
            "arena",
            "ordblks",
            "smblks",
            "hblks",
            "hblkhd",
            "usmblks",
            "fsmblks",
            "uordblks",
            "fordblks",
            "keepcost",
        )
    ]


def heap_in_use_mb() -> float | None:
    """Bytes malloc has handed out and not got back (glibc >= 2.33), MB.

    RSS also counts memory that was freed but that the allocator keeps (holes
    left in its heap): flat in-use with growing RSS is fragmentation, not a leak.
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        fn = libc.mallinfo2
    except (OSError, AttributeError):
        return None
    fn.restype = _MallInfo2
    info = fn()
    return (info.uordblks + info.hblkhd) / 2**20


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def resets(
    env: segswarm.SegregationEnv, count: int, steps: int, every: int
) -> list[tuple[int, float]]:
    """RSS every ``every`` of ``count`` short episodes (reset + ``steps`` steps)."""
    rng = np.random.default_rng(0)
    samples = [(0, rss_mb())]
    heap = [heap_in_use_mb()]
    print(f"start RSS {samples[0][1]:.1f} MB")
    t0 = time.perf_counter()
    for k in range(1, count + 1):
        env.reset(seed=k)
        for _ in range(steps):
            if env.episode_over:
                break
            env.step({a: int(rng.integers(9)) for a in env.agents})
        if k % every == 0:
            # Old worlds are freed by the cycle collector (pymunk bodies and
            # shapes refer to each other): collect, so RSS shows what is kept.
            gc.collect()
            samples.append((k, rss_mb()))
            heap.append(heap_in_use_mb())
            in_use = "" if heap[-1] is None else f"  heap in use {heap[-1]:8.2f} MB"
            print(
                f"reset {k:>7}: RSS {samples[-1][1]:8.2f} MB{in_use}  "
                f"({k / (time.perf_counter() - t0):.0f} resets/s)",
                flush=True,
            )
    if len(samples) > 2:
        (k1, m1), (k2, m2) = samples[1], samples[-1]
        print(
            f"drift after reset {k1}: RSS {m2 - m1:+.2f} MB over {k2 - k1} resets "
            f"({1024 * (m2 - m1) / (k2 - k1):+.2f} KB per reset)"
        )
        h1, h2 = heap[1], heap[-1]
        if h1 is not None and h2 is not None:
            print(f"                  heap in use {h2 - h1:+.2f} MB")
    return samples


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--size", default="10r×8g", help="setup, ROBOTSr×GROUPSg")
    p.add_argument("--steps", type=int, default=100_000, help="steps in all")
    p.add_argument("--every", type=int, default=10_000, help="report interval")
    p.add_argument("--resets", type=int, default=0, help="short episodes instead")
    p.add_argument(
        "--episode-steps", type=int, default=2, help="steps per short episode"
    )
    p.add_argument("--json", default=None, help="write the samples to this file")
    args = p.parse_args(argv)
    r, g = parse_setup(args.size, legacy_order=GROUPS_ROBOTS, name="--size")
    env = segswarm.parallel_env(n_groups=g, robots_per_group=r, max_steps=1000)
    if args.resets:
        samples = resets(env, args.resets, args.episode_steps, args.every)
        if args.json:
            atomic_write_json(args.json, {"size": args.size, "samples": samples})
        return 0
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
