"""Every ``segswarm`` command's implementation; the parser is :mod:`segswarm.cli`.

Each ``cmd_*`` function takes the parsed arguments of its subcommand and
returns the exit status: :func:`cmd_demo`, :func:`cmd_record`,
:func:`cmd_bench` (with :func:`bench_steps`), :func:`cmd_swarm_report`, and
:func:`cmd_experiment`, which takes the raw arguments and hands them to the
baselines of a source checkout.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from segswarm.files import atomic_write_json, atomic_write_text


def _progress(done: int, total: int, label: str) -> None:
    if not sys.stderr.isatty():
        return
    width = 30
    filled = int(width * done / max(total, 1))
    sys.stderr.write(
        f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}"
    )
    if done >= total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _learner_controller(name: str, q: int, seed: int, obs_size: int) -> Any:
    """The demo learners' controller (obs -> action): goal, random or shipped."""
    if name == "goal":
        return lambda obs: q
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: int(rng.integers(q + 1))
    from segswarm.policies.learned import shipped_policy

    # Sizes checked at load: a learner of another env is refused before it acts.
    return shipped_policy(name, n_actions=q + 1, obs_size=obs_size)


def cmd_demo(args: argparse.Namespace) -> int:
    """Run a whole crossing and write it as a GIF, MP4 or PNG strip.

    The episode runs until every learner finished, then the scripted swarm goes
    on until every group arrived or ``--steps`` ran out (:mod:`segswarm.demo`).
    """
    import segswarm
    from segswarm.demo import run_crossing
    from segswarm.render import write_frames

    env = segswarm.parallel_env(
        n_groups=args.groups,
        robots_per_group=args.robots_per_group,
        n_learners=args.learners,
        scripted_policy=args.policy,
        max_steps=args.steps,
        render_mode="rgb_array",
        map=args.map,
    )
    control = _learner_controller(
        args.learner_policy, env.config.n_sectors, args.seed, env.config.obs_size
    )
    crossing = run_crossing(
        env,
        control,
        args.steps,
        every=args.every,
        seed=args.seed,
        legend=not args.no_legend,
        progress=lambda done, total: _progress(done, total, "demo"),
    )
    if crossing.steps < args.steps:  # stopped early: every group arrived
        _progress(args.steps, args.steps, "demo")
    write_frames(crossing.frames, args.out, fps=args.fps)
    outcomes = ", ".join(
        f"{a}: {name} at step {step}"
        for a, (name, step) in sorted(crossing.outcomes.items())
    )
    arrival = (
        f"every group arrived by step {crossing.steps}"
        if crossing.arrived
        else f"not every group arrived in {crossing.steps} steps"
    )
    print(
        f"wrote {args.out}: {len(crossing.frames)} frames, {arrival}, "
        f"{crossing.contacts} contacts" + (f"; {outcomes}" if outcomes else "")
    )
    env.close()
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    """Record a whole crossing as JSON (positions per step, learners, outcomes)."""
    import json

    import segswarm
    from segswarm.demo import episode_record, record_frame, run_crossing

    env = segswarm.parallel_env(
        n_groups=args.groups,
        robots_per_group=args.robots_per_group,
        n_learners=args.learners,
        scripted_policy=args.policy,
        max_steps=args.steps,
        map=args.map,
    )
    control = _learner_controller(
        args.learner_policy, env.config.n_sectors, args.seed, env.config.obs_size
    )
    crossing = run_crossing(
        env, control, args.steps, every=args.every, seed=args.seed, capture=record_frame
    )
    doc = episode_record(
        env,
        crossing,
        seed=args.seed,
        policy=args.policy,
        learner_policy=args.learner_policy,
    )
    atomic_write_text(args.out, json.dumps(doc, separators=(",", ":")) + "\n")
    outcomes = ", ".join(
        f"{a}: {o['outcome']} at step {o['step']}"
        for a, o in sorted(doc["outcomes"].items())
    )
    print(
        f"wrote {args.out}: {len(crossing.frames)} frames of {doc['setup']}, "
        f"{crossing.steps} steps" + (f"; {outcomes}" if outcomes else "")
    )
    env.close()
    return 0


def bench_steps(
    groups: int, robots: int, steps: int, policy: str, seed: int = 0
) -> dict[str, Any]:
    """Steps/s of full env steps (1 learner, policy + ORCA + physics + sensing)."""
    import segswarm

    env = segswarm.parallel_env(
        n_groups=groups,
        robots_per_group=robots,
        scripted_policy=policy,
        max_steps=10**6,
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    done_steps = 0
    t0 = time.perf_counter()
    while done_steps < steps:
        if not env.agents:
            env.reset()
        env.step({a: int(rng.integers(env.config.n_sectors + 1)) for a in env.agents})
        done_steps += 1
    dt = time.perf_counter() - t0
    return {
        "groups": groups,
        "robots_per_group": robots,
        "n": groups * robots,
        "policy": policy,
        "steps": steps,
        "seconds": dt,
        "steps_per_s": steps / dt,
        "robot_steps_per_s": steps * groups * robots / dt,
    }


def cmd_bench(args: argparse.Namespace) -> int:
    """``segswarm bench``: print steps/s per size (and write JSON)."""
    from segswarm.setups import format_setup

    rows = []
    for g, r in args.sizes:
        row = bench_steps(g, r, args.steps, args.policy)
        rows.append(row)
        print(
            f"{format_setup(r, g):>9}  n={g * r:>6}  "
            f"{row['steps_per_s']:9.1f} steps/s"
            f"  {row['robot_steps_per_s']:11.0f} robot-steps/s"
        )
    if args.json:
        atomic_write_json(args.json, rows)
    return 0


def cmd_swarm_report(args: argparse.Namespace) -> int:
    """``segswarm swarm-report``: scripted-swarm quality table over a grid."""
    from segswarm.report import format_table, format_terminal, swarm_report

    rows = swarm_report(
        args.robots,
        args.groups,
        args.policies,
        args.seeds,
        args.max_steps,
        progress=_progress,
        world_map=args.map,
    )
    table = format_table(rows)
    print(format_terminal(rows))
    if args.json:
        atomic_write_json(args.json, rows)
    if args.markdown:
        atomic_write_text(args.markdown, table + "\n")
    return 0


def cmd_experiment(argv: list[str]) -> int:
    """``segswarm experiment ...``: ``python -m baselines run ...``.

    The baselines are not part of the installed package (research scripts with
    heavy dependencies): they import only where a source checkout is on the
    path, e.g. ``python -m`` from the repository root.
    """
    try:
        from baselines.run import main as run_main
    except ImportError as exc:
        raise SystemExit(
            "segswarm experiment needs the baselines of a source checkout: from "
            "the repository root, after pip install -e '.[train]', run "
            "python -m baselines run (the same options), or put the "
            f"checkout on PYTHONPATH (import failed: {exc})"
        ) from None
    return int(run_main(argv, prog="segswarm experiment"))


__all__ = [
    "bench_steps",
    "cmd_bench",
    "cmd_demo",
    "cmd_experiment",
    "cmd_record",
    "cmd_swarm_report",
]
