"""The ``segswarm demo`` and ``segswarm record`` commands (the parser is in cli)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from segswarm.files import atomic_write_text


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
