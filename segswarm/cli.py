"""The ``segswarm`` command line: demo, bench, swarm-report.

Run ``segswarm --help`` or ``segswarm <command> --help``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from segswarm._io import atomic_write_json, atomic_write_text


def _int_in(low: int, high: int | None = None) -> Any:
    """An argparse type: an int in [low, high]."""
    valid = f"an int >= {low}" if high is None else f"an int in [{low}, {high}]"

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {valid}, got {text!r}"
            ) from None
        if v < low or (high is not None and v > high):
            raise argparse.ArgumentTypeError(f"expected {valid}, got {v}")
        return v

    return parse


_positive_int = _int_in(1)
_non_negative_int = _int_in(0)
# A GIF's frame delays are in 1/100 s: faster than 100 fps cannot be stored.
_gif_fps = _int_in(1, 100)


def _positive_int_list(text: str) -> list[int]:
    """An argparse type: a comma list of positive ints (``5,10,15``)."""
    parts = text.split(",")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a comma list of positive ints like 5,10, got {text!r}"
        ) from None
    if any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected a comma list of positive ints like 5,10, got {text!r}"
        )
    return values


def _name_list(text: str) -> list[str]:
    """An argparse type: a comma list of non-empty names."""
    names = [p.strip() for p in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(
            f"expected a comma list of names like fl-orca,goal-orca, got {text!r}"
        )
    return names


def _sizes(text: str) -> list[tuple[int, int]]:
    """An argparse type: a comma list of GROUPSxROBOTS sizes (``8x10,8x25``)."""
    out = []
    for part in text.split(","):
        try:
            g, r = (int(x) for x in part.lower().split("x"))
        except ValueError:
            g = r = 0
        if g < 1 or r < 1:
            raise argparse.ArgumentTypeError(
                f"expected GROUPSxROBOTS items of positive ints like 8x10, got {part!r}"
            )
        out.append((g, r))
    return out


def _file_out(text: str) -> str:
    """An argparse type: a file to write (refused now if it is a directory)."""
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(
            f"expected a file path, got the directory {text!r}"
        )
    return text


def _gif_out(text: str) -> str:
    """An argparse type: the path of the GIF to write."""
    from segswarm.render import check_gif_path

    try:
        return check_gif_path(text, "the output")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _learner_policy(text: str) -> str:
    """An argparse type: goal, random or a shipped learner's name."""
    from segswarm.policies.learned import shipped_checkpoints

    names = ["goal", "random", *sorted(shipped_checkpoints())]
    if text not in names:
        raise argparse.ArgumentTypeError(
            f"expected one of {', '.join(names)}, got {text!r}"
        )
    return text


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
    """Run an episode and write an animated GIF (learners in black)."""
    import segswarm
    from segswarm.env import OUTCOMES
    from segswarm.render import write_gif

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
    obs, infos = env.reset(seed=args.seed)
    frames = [env.render()]
    for t in range(args.steps):
        obs, _, _, _, step_infos = env.step({a: control(obs[a]) for a in env.agents})
        infos.update(step_infos)
        if t % args.every == 0:
            frames.append(env.render())
        _progress(t + 1, args.steps, "demo")
        if env.episode_over:
            break
    write_gif([f for f in frames if f is not None], args.out, fps=args.fps)
    outcomes = ", ".join(
        f"{a}: {OUTCOMES[int(info['outcome'])]}" for a, info in sorted(infos.items())
    )
    print(
        f"wrote {args.out}: {len(frames)} frames, {env.step_count} steps, "
        f"{env.collisions_so_far} contacts" + (f"; {outcomes}" if outcomes else "")
    )
    env.close()
    return 0


def _experiment(argv: list[str]) -> int:
    """``segswarm experiment ...``: ``python -m baselines.experiment ...``.

    The baselines are not part of the installed package (research scripts with
    heavy dependencies): they import only where a source checkout is on the
    path, e.g. ``python -m`` from the repository root.
    """
    try:
        from baselines.experiment import main as experiment_main
    except ImportError as exc:
        raise SystemExit(
            "segswarm experiment needs the baselines of a source checkout: from "
            "the repository root, after pip install -e '.[train]', run "
            "python -m baselines.experiment (the same options), or put the "
            f"checkout on PYTHONPATH (import failed: {exc})"
        ) from None
    return int(experiment_main(argv))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``segswarm`` command."""
    p = argparse.ArgumentParser(prog="segswarm", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="animate a swarm crossing and write a GIF")
    d.add_argument("--groups", type=_positive_int, default=8, help="number of groups")
    d.add_argument(
        "--robots-per-group",
        type=_positive_int,
        default=10,
        help="robots in each group (>= 2)",
    )
    d.add_argument(
        "--learners",
        type=_non_negative_int,
        default=1,
        help="learning robots (0: none)",
    )
    d.add_argument(
        "--learner-policy",
        type=_learner_policy,
        default="goal",
        help="what the learners do: goal, random, or a shipped trained learner "
        "(ddqn-5x1, ddqn-5x2; numpy only)",
    )
    d.add_argument("--policy", default="fl-orca", help="scripted policy name")
    d.add_argument(
        "--map",
        default="empty",
        help="the map: a built-in name (empty, doorway, corridor, pillars, "
        "cross) or a .json map file",
    )
    d.add_argument("--steps", type=_positive_int, default=400, help="control steps")
    d.add_argument(
        "--every", type=_positive_int, default=2, help="keep every k-th frame"
    )
    d.add_argument("--fps", type=_gif_fps, default=15, help="GIF frame rate (1 to 100)")
    d.add_argument("--seed", type=_non_negative_int, default=0, help="episode seed")
    d.add_argument(
        "--out", type=_gif_out, default="demo.gif", help="output path (a .gif)"
    )
    d.set_defaults(func=cmd_demo)

    b = sub.add_parser("bench", help="time full env steps (steps/s) at several sizes")
    b.add_argument(
        "--sizes",
        type=_sizes,
        default="8x10,8x25",
        help="comma list of GROUPSxROBOTS",
    )
    b.add_argument(
        "--steps", type=_positive_int, default=300, help="timed steps per size"
    )
    b.add_argument("--policy", default="fl-orca", help="scripted policy name")
    b.add_argument(
        "--json",
        type=_file_out,
        default=None,
        help="also write the results to this JSON file",
    )
    b.set_defaults(func=cmd_bench_inline)

    r = sub.add_parser(
        "swarm-report", help="quality of the scripted swarm over the paper grid"
    )
    r.add_argument(
        "--robots",
        type=_positive_int_list,
        default="5,10,15,20,25",
        help="robots per group, comma list",
    )
    r.add_argument(
        "--groups",
        type=_positive_int_list,
        default="1,2,3,4,8",
        help="groups, comma list",
    )
    r.add_argument("--seeds", type=_positive_int, default=10, help="episodes per setup")
    r.add_argument(
        "--policies",
        type=_name_list,
        default="fl-orca,goal-orca",
        help="policies to compare, comma list",
    )
    r.add_argument(
        "--max-steps", type=_positive_int, default=1000, help="episode length"
    )
    r.add_argument(
        "--map",
        default="empty",
        help="the map: a built-in name (empty, doorway, corridor, pillars, "
        "cross) or a .json map file",
    )
    r.add_argument(
        "--json",
        type=_file_out,
        default=None,
        help="also write the rows to this JSON file",
    )
    r.add_argument(
        "--markdown",
        type=_file_out,
        default=None,
        help="also write the table to this file",
    )
    r.set_defaults(func=cmd_swarm_report)

    sub.add_parser(
        "experiment",
        help="the experiment presets of the baselines (single-learner and MARL "
        "studies), i.e. python -m baselines.experiment: segswarm experiment "
        "--preset quick; see segswarm experiment --help",
        add_help=False,
    )
    return p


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


def cmd_bench_inline(args: argparse.Namespace) -> int:
    """``segswarm bench``: print steps/s per size (and write JSON)."""
    rows = []
    for g, r in args.sizes:
        row = bench_steps(g, r, args.steps, args.policy)
        rows.append(row)
        print(
            f"{g:>3} groups x {r:>3} robots  n={g * r:>6}  "
            f"{row['steps_per_s']:9.1f} steps/s"
            f"  {row['robot_steps_per_s']:11.0f} robot-steps/s"
        )
    if args.json:
        atomic_write_json(args.json, rows)
    return 0


def cmd_swarm_report(args: argparse.Namespace) -> int:
    """``segswarm swarm-report``: scripted-swarm quality table over a grid."""
    from segswarm.report import format_table, swarm_report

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
    print(table)
    if args.json:
        atomic_write_json(args.json, rows)
    if args.markdown:
        atomic_write_text(args.markdown, table + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``segswarm`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["experiment"]:
        return _experiment(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, TypeError, OSError) as exc:
        # Bad values the parser cannot see (a config field out of range, an
        # unwritable output): one line, no traceback.
        parser.exit(2, f"segswarm {args.command}: error: {exc}\n")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
