"""Training speed of every baseline, and whether batching changed what they learn.

Speed: frames/s of each algorithm end to end (wall clock and per CPU-second of
the process), median of ``--repeat`` runs, with where the wall time went
(the checkpoint's ``stage_seconds``: env, policy, collector plumbing, replay,
update...)::

    python -m benchmarks.bench_train speed --algos ddqn,iql,vdn,qmix,mappo,ippo \\
        --setup 5x2 --team 5x2/k2 --frames 10000 --repeat 3
    python -m benchmarks.bench_train speed --quick        # CI smoke: seconds

``--set field=value`` (repeatable) overrides config fields of every run, e.g.
``--set worlds=1``; fields a config lacks are skipped, so the command also
times older versions of the baselines.

Learning: DDQN trained with each of two settings (``--arms``, default
``worlds=1`` - one env, the schedule of earlier versions - against the
default), ``--seeds`` seeds each, every learner then tested on the same
``--episodes`` episodes; a two-sided Mann-Whitney U test and an exact
permutation test on the per-seed success rates say whether the arms differ::

    python -m benchmarks.bench_train learning --setup 5x2 --frames 25000 \\
        --seeds 5 --episodes 50 --workers 2
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import multiprocessing as mp
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

ALGOS = ("ddqn", "iql", "vdn", "qmix", "mappo", "ippo")
# The stages a training reports (checkpoint["stage_seconds"]), in table order.
STAGES = (
    "setup",
    "env",
    "policy",
    "collector",
    "replay",
    "advantages",
    "update",
    "eval",
    "other",
)


def parse_value(text: str) -> Any:
    """``"32"`` -> 32, ``"0.25"`` -> 0.25, ``"true"`` -> True, else the text."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_sets(items: list[str]) -> dict[str, Any]:
    """``["worlds=1", "fused_adam=false"]`` -> ``{"worlds": 1, ...}``."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set takes field=value: got {item!r}")
        out[key.strip().replace("-", "_")] = parse_value(value.strip())
    return out


def make_config(algo: str, unit: str, frames: int, overrides: dict[str, Any]) -> Any:
    """The config of one run (``unit``: a setup for one seat, a team for a team).

    The learner comes from the registry (:mod:`baselines.learners`); overrides
    that are not fields of its config are dropped (``--set`` is shared by all).
    """
    from baselines.learners import get_learner

    learner = get_learner(algo)
    fields = {f.name for f in dataclasses.fields(learner.api().CONFIG)}
    wanted = {
        "eval_episodes": 0,
        "total_frames": frames,
        "tensorboard": False,
        **overrides,
    }
    seed = int(wanted.pop("seed", 0))
    cfg = learner.config(seed, unit, {k: v for k, v in wanted.items() if k in fields})
    return dataclasses.replace(cfg, progress=False)


def train_fn(algo: str) -> Any:
    """The ``train`` function of ``algo`` (its registry entry's)."""
    from baselines.learners import get_learner

    return get_learner(algo).train


def time_one(algo: str, cfg: Any) -> dict[str, Any]:
    """Train once; frames, wall and CPU seconds, and the stage split."""
    train = train_fn(algo)
    c0 = time.process_time()
    ckpt = train(cfg)
    cpu = time.process_time() - c0
    return {
        "frames": int(ckpt["frames"]),
        "wall_s": float(ckpt["train_seconds"]),
        "cpu_s": cpu,
        "stages": {k: float(v) for k, v in ckpt.get("stage_seconds", {}).items()},
    }


def speed(args: argparse.Namespace) -> dict[str, Any]:
    """Time every algorithm ``--repeat`` times; print the table."""
    import torch

    torch.set_num_threads(1)
    overrides = parse_sets(args.set)
    algos = [a.strip() for a in args.algos.split(",") if a.strip()]
    rows = []
    from baselines.learners import get_learner

    for algo in algos:
        unit = args.setup if get_learner(algo).seats == "one" else args.team
        cfg = make_config(algo, unit, args.frames, overrides)
        runs = [time_one(algo, cfg) for _ in range(args.repeat)]
        fps = [r["frames"] / r["wall_s"] for r in runs]
        cpu_fps = [r["frames"] / r["cpu_s"] for r in runs]
        mid = sorted(range(len(runs)), key=lambda i: fps[i])[len(runs) // 2]
        rows.append(
            {
                "algo": algo,
                "unit": unit,
                "worlds": getattr(cfg, "worlds", 1),
                "frames": runs[mid]["frames"],
                "fps": statistics.median(fps),
                "fps_runs": fps,
                "cpu_fps": statistics.median(cpu_fps),
                "cpu_fps_runs": cpu_fps,
                # The median run's stages, µs per frame of wall time.
                "stage_us": {
                    k: 1e6 * v / runs[mid]["frames"]
                    for k, v in runs[mid]["stages"].items()
                },
            }
        )
        print(_row(rows[-1]), flush=True)
    return {"mode": "speed", "overrides": overrides, "rows": rows, **_machine()}


def _row(r: dict[str, Any]) -> str:
    stages = ", ".join(
        f"{k} {r['stage_us'][k]:.0f}" for k in STAGES if k in r["stage_us"]
    )
    runs = "/".join(f"{x:.0f}" for x in r["fps_runs"])
    return (
        f"{r['algo']:5s} {r['unit']:8s} B={r['worlds']:<3} {r['fps']:6.0f} frames/s "
        f"(runs {runs}), {r['cpu_fps']:6.0f} per CPU-s"
        + (f" | µs/frame: {stages}" if stages else "")
    )


def _machine() -> dict[str, Any]:
    load = Path("/proc/loadavg")
    return {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "load": load.read_text().split()[:3] if load.exists() else None,
    }


# -- learning equivalence ------------------------------------------------------------


def learn_one(job: tuple[str, dict[str, Any], int, str, int, int]) -> dict[str, Any]:
    """Train DDQN with one arm's settings and seed; test on fixed episodes."""
    import torch

    from baselines.common import Setup
    from baselines.learners.ddqn import train
    from baselines.learners.nets import policy_from_checkpoint
    from baselines.scoring.evaluate import evaluate, summarise

    torch.set_num_threads(1)
    arm, overrides, seed, setup, frames, episodes = job
    cfg = make_config("ddqn", setup, frames, {**overrides, "seed": seed})
    c0 = time.process_time()
    ckpt = train(cfg)
    cpu = time.process_time() - c0
    # The same test episodes for every arm and seed (common random numbers).
    s = summarise(evaluate(policy_from_checkpoint(ckpt), Setup.parse(setup), episodes))
    return {
        "arm": arm,
        "seed": seed,
        "success_rate": s["success_rate"],
        "frames": ckpt["frames"],
        "train_fps": ckpt["frames"] / ckpt["train_seconds"],
        "cpu_fps": ckpt["frames"] / cpu,
    }


def permutation_p(a: list[float], b: list[float], draws: int = 200_000) -> float:
    """Two-sided permutation test on the difference of means.

    Exact (every split of the pooled values) up to ``draws`` splits; beyond
    that, ``draws`` random splits (seeded), the observed one counted once.
    """
    pooled = np.array(a + b)
    observed = abs(np.mean(a) - np.mean(b)) - 1e-12
    n = len(a)
    if math.comb(len(pooled), n) <= draws:
        splits: Any = itertools.combinations(range(len(pooled)), n)
        hits = total = 0
    else:
        rng = np.random.default_rng(0)
        splits = (rng.permutation(len(pooled))[:n] for _ in range(draws))
        hits = total = 1
    for idx in splits:
        mask = np.zeros(len(pooled), dtype=bool)
        mask[list(idx)] = True
        hits += abs(pooled[mask].mean() - pooled[~mask].mean()) >= observed
        total += 1
    return hits / total


def learning(args: argparse.Namespace) -> dict[str, Any]:
    """Both arms x every seed; the per-seed table and the two tests."""
    from scipy.stats import mannwhitneyu

    given = [a.strip() for a in args.arms.split(";")]
    if len(given) != 2:
        raise SystemExit("--arms takes two settings separated by ';'")
    sets = [parse_sets([x for x in arm.split(",") if x]) for arm in given]
    arms = [arm or "defaults" for arm in given]
    jobs = [
        (arm, s, seed, args.setup, args.frames, args.episodes)
        for seed in range(args.first_seed, args.first_seed + args.seeds)
        for arm, s in zip(arms, sets, strict=True)
    ]
    t0 = time.perf_counter()
    if args.workers > 1:
        with mp.get_context("spawn").Pool(args.workers) as pool:
            results = pool.map(learn_one, jobs, chunksize=1)
    else:
        results = [learn_one(j) for j in jobs]
    rates = {
        arm: [r["success_rate"] for r in results if r["arm"] == arm] for arm in arms
    }
    a, b = rates[arms[0]], rates[arms[1]]
    u = mannwhitneyu(a, b, alternative="two-sided")
    out = {
        "mode": "learning",
        "setup": args.setup,
        "frames": args.frames,
        "episodes": args.episodes,
        "arms": arms,
        "results": results,
        "mean_success": {arm: float(np.mean(v)) for arm, v in rates.items()},
        "sd_success": {arm: float(np.std(v, ddof=1)) for arm, v in rates.items()},
        "mannwhitney_u": float(u.statistic),
        "mannwhitney_p": float(u.pvalue),
        "permutation_p": permutation_p(a, b),
        "wall_s": time.perf_counter() - t0,
        **_machine(),
    }
    print(f"DDQN {args.setup}, {args.frames} frames, {args.episodes} test episodes")
    print("| seed | " + " | ".join(arms) + " |")
    print("| --: | " + " | ".join("--:" for _ in arms) + " |")
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        cells = [
            f"{r['success_rate']:.2f}"
            for arm in arms
            for r in results
            if r["arm"] == arm and r["seed"] == seed
        ]
        print(f"| {seed} | " + " | ".join(cells) + " |")
    for stat in ("mean", "sd"):
        cells = [f"{out[stat + '_success'][arm]:.3f}" for arm in arms]
        print(f"| {stat} | " + " | ".join(cells) + " |")
    print(
        f"Mann-Whitney U = {out['mannwhitney_u']:.1f}, p = {out['mannwhitney_p']:.3f}; "
        f"permutation p = {out['permutation_p']:.3f}; {out['wall_s']:.0f} s"
    )
    for arm in arms:
        fps = [r["train_fps"] for r in results if r["arm"] == arm]
        print(f"  {arm}: median {statistics.median(fps):.0f} frames/s while training")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    sp = sub.add_parser("speed", help="frames/s per algorithm, stage split")
    sp.add_argument("--algos", default=",".join(ALGOS))
    sp.add_argument("--setup", default="5x2", help="DDQN's setup")
    sp.add_argument("--team", default="5x2/k2/one-per-group", help="MARL team")
    sp.add_argument("--frames", type=int, default=10_000)
    sp.add_argument("--repeat", type=int, default=3)
    sp.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    sp.add_argument("--quick", action="store_true", help="a smoke run: seconds")
    sp.add_argument("--out", default="", help="also write the results as JSON")
    lp = sub.add_parser("learning", help="DDQN success per seed, two arms")
    lp.add_argument("--setup", default="5x2")
    lp.add_argument("--frames", type=int, default=25_000)
    lp.add_argument("--seeds", type=int, default=5)
    lp.add_argument("--first-seed", type=int, default=0)
    lp.add_argument("--episodes", type=int, default=50)
    lp.add_argument(
        "--arms", default="worlds=1;", help="two field=value,... lists, ';' apart"
    )
    lp.add_argument("--workers", type=int, default=2)
    lp.add_argument("--out", default="", help="also write the results as JSON")
    args = parser.parse_args(argv)
    if args.mode == "speed":
        if args.quick:
            args.frames, args.repeat = 600, 1
            args.set = [
                "init_random_frames=200",
                "frames_per_batch=100",
                *args.set,
            ]
        result = speed(args)
    else:
        result = learning(args)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
