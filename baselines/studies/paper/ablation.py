r"""Controlled ablations: variants of the learner on one setup, in one process.

Every variant is trained and tested on the same setup and the same test seeds,
next to the heuristics, inside one Python process: the env code is imported
once, so a scripted swarm that changes on disk mid-way cannot confound the
comparison (the env version is printed with the table).

Example::

    python -m baselines paper-ablation --setup 5x2 --episodes 100 \
        --variants "paper-40k:total_frames=40000" \
        "goal-40k:total_frames=40000,observation=paper+goal"
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from baselines.common import Setup, parse_bool
from baselines.engine.results import env_version
from baselines.scoring.evaluate import evaluate, summarise
from baselines.scoring.heuristics import make_heuristic
from baselines.scoring.stats import fisher_p, wilson_interval


def parse_variant(text: str) -> tuple[str, dict[str, Any]]:
    """``"name:field=value,field=value"`` -> (name, DDQNConfig overrides)."""
    from baselines.learners.ddqn import DDQNConfig

    name, _, spec = text.partition(":")
    kinds = {f.name: f.type for f in dataclasses.fields(DDQNConfig)}
    overrides: dict[str, Any] = {}
    for item in filter(None, spec.split(",")):
        key, _, value = item.partition("=")
        if key not in kinds:
            raise ValueError(f"variant {name!r}: DDQNConfig has no field {key!r}")
        kind = kinds[key]
        convs: dict[str, Callable[[str], Any]] = {
            "int": int,
            "float": float,
            "bool": parse_bool,
        }
        conv = convs.get(str(kind), str)
        overrides[key] = conv(value)
    return name, overrides


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: train the variants, test them and the heuristics, print."""
    from baselines.learners.ddqn import DDQNConfig, train
    from baselines.learners.nets import GreedyPolicy, policy_from_checkpoint

    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--setup", default="5r×2g", help="ROBOTSr×GROUPSg (default 5r×2g)"
    )
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=777, help="first test seed")
    parser.add_argument("--train-seed", type=int, default=11)
    parser.add_argument("--variants", nargs="+", required=True)
    parser.add_argument("--heuristics", default="goal,follow")
    parser.add_argument("--out", default=None, help="write results as JSON here")
    args = parser.parse_args(argv)
    setup = Setup.from_input(args.setup)
    results: list[dict[str, Any]] = []
    policies: list[tuple[str, Any, str, dict[str, Any]]] = [
        (h, make_heuristic(h), "paper", {}) for h in args.heuristics.split(",") if h
    ]
    for text in args.variants:
        name, overrides = parse_variant(text)
        cfg = DDQNConfig(
            **{"eval_episodes": 0, **overrides},
            setup=setup.name,
            seed=args.train_seed,
            progress=False,
            tensorboard=False,
        )
        t0 = time.perf_counter()
        ckpt = train(cfg)
        policy: GreedyPolicy = policy_from_checkpoint(ckpt)
        info = {
            "frames": ckpt["frames"],
            "train_seconds": round(time.perf_counter() - t0, 1),
            "fps": round(ckpt["fps"]),
            "explored_states": ckpt["explored_states"],
        }
        policies.append((name, policy, cfg.observation, info))
    for name, policy, observation, info in policies:
        s = summarise(
            evaluate(
                policy, setup, args.episodes, seed=args.seed, observation=observation
            )
        )
        lo, hi = wilson_interval(s["success"], s["episodes"])
        results.append({"name": name, **s, "ci99": [lo, hi], **info})
    best_h = max(
        (r for r in results if r["name"] in args.heuristics.split(",")),
        key=lambda r: r["success"],
        default=None,
    )
    print(
        f"setup {setup.label}, {args.episodes} episodes from seed {args.seed}, "
        f"env {env_version()}"
    )
    print(
        "| variant | success % [99% CI] | collision | lost | captured | timeout "
        "| frames | frames/s | explored | p vs best heuristic |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        p = (
            fisher_p(r["success"], r["episodes"], best_h["success"], best_h["episodes"])
            if best_h and r is not best_h
            else float("nan")
        )
        print(
            f"| {r['name']} | {100 * r['success_rate']:.0f} "
            f"[{100 * r['ci99'][0]:.0f}, {100 * r['ci99'][1]:.0f}] | "
            f"{r['collision']} | {r['lost']} | {r['captured']} | {r['timeout']} | "
            f"{r.get('frames', '—')} | {r.get('fps', '—')} | "
            f"{r.get('explored_states', '—')} | {p:.2g} |"
        )
    if args.out:
        Path(args.out).write_text(
            json.dumps({"env_version": env_version(), "results": results}, indent=1)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
