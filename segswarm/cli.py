"""The segswarm command line: demo, record, bench, swarm-report, experiment.

Run segswarm --help or segswarm COMMAND --help. Setups are written
ROBOTSr×GROUPSg (10r×3g: 10 robots per group × 3 groups; ASCII 10rx3g).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from segswarm.commands import (
    cmd_bench,
    cmd_demo,
    cmd_experiment,
    cmd_record,
    cmd_swarm_report,
)

# Also re-exported from here until the baselines import it from
# segswarm.helpformat (issue 27).
from segswarm.helpformat import HelpFormatter

# This module is the parser and the dispatch: every command's implementation
# is in segswarm.commands. (The docstring above is the parser's description.)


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


def _note_deprecations(caught: list[warnings.WarningMessage]) -> None:
    """Show caught notation warnings as one plain line each on stderr."""
    for w in caught:
        sys.stderr.write(f"segswarm: deprecated: {w.message}\n")


def _sizes(text: str) -> list[tuple[int, int]]:
    """An argparse type: a comma list of setups (``10r×8g,25r×8g``).

    Returns (groups, robots per group) pairs. The untagged ``8x10`` of earlier
    versions (groups x robots) is read so, with a deprecation note.
    """
    from segswarm.setups import GROUPS_ROBOTS, SetupNotationWarning, parse_setup

    out = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SetupNotationWarning)
        for part in text.split(","):
            try:
                r, g = parse_setup(part, legacy_order=GROUPS_ROBOTS, name="size")
            except ValueError:
                raise argparse.ArgumentTypeError(
                    "expected a comma list of setups ROBOTSr×GROUPSg like "
                    f"10r×8g,25r×8g (or 10rx8g), got {part!r}"
                ) from None
            out.append((g, r))
    _note_deprecations(caught)
    return out


def _file_out(text: str) -> str:
    """An argparse type: a file to write (refused now if it is a directory)."""
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(
            f"expected a file path, got the directory {text!r}"
        )
    return text


def _frames_out(text: str) -> str:
    """An argparse type: the .gif, .mp4 or .png to write."""
    from segswarm.render import check_out_path

    try:
        return check_out_path(text, "the output")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _shipped_names() -> list[str]:
    from segswarm.policies.learned import shipped_checkpoints

    return sorted(shipped_checkpoints())


def _policy_names() -> list[str]:
    from segswarm.policies import POLICIES

    return sorted(POLICIES)


def _learner_policy(text: str) -> str:
    """An argparse type: goal, random or a shipped learner's name."""
    from segswarm.policies.learned import shipped_checkpoints

    names = ["goal", "random", *sorted(shipped_checkpoints())]
    if text not in names:
        raise argparse.ArgumentTypeError(
            f"expected one of {', '.join(names)}, got {text!r}"
        )
    return text


def _json_out(text: str) -> str:
    """An argparse type: the .json file to write."""
    path = _file_out(text)
    if not path.lower().endswith(".json"):
        raise argparse.ArgumentTypeError(f"expected a .json file, got {text!r}")
    return path


def _episode_args(p: argparse.ArgumentParser) -> None:
    """The options of an episode (demo, record): sizes, policies, budget, seed."""
    p.add_argument("--groups", type=_positive_int, default=8, help="number of groups")
    p.add_argument(
        "--robots-per-group",
        type=_positive_int,
        default=10,
        help="robots in each group (>= 2)",
    )
    p.add_argument(
        "--learners",
        type=_non_negative_int,
        default=1,
        help="learning robots (0: none)",
    )
    p.add_argument(
        "--learner-policy",
        type=_learner_policy,
        default="goal",
        metavar="NAME",
        help="what the learners do: goal (head for the goal), random, or a "
        "shipped trained learner: " + ", ".join(_shipped_names()) + " (ddqn-5x2: "
        "trained on 5r×2g; numpy only)",
    )
    p.add_argument(
        "--policy",
        default="fl-orca",
        choices=_policy_names(),
        metavar="NAME",
        help="scripted policy of the other robots: " + ", ".join(_policy_names()),
    )
    p.add_argument(
        "--map",
        default="empty",
        help="the map: a built-in name (empty, doorway, corridor, pillars, "
        "cross) or a .json map file",
    )
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=400,
        help="step budget: the episode's max_steps, and the demo's",
    )
    p.add_argument(
        "--every", type=_positive_int, default=2, help="keep every k-th frame"
    )
    p.add_argument("--seed", type=_non_negative_int, default=0, help="episode seed")


_Help = HelpFormatter


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``segswarm`` command."""
    p = argparse.ArgumentParser(
        prog="segswarm", description=__doc__, formatter_class=_Help
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser(
        "demo",
        help="animate a whole swarm crossing: GIF, MP4 or PNG strip",
        description="Run an episode with learners, then the scripted swarm until "
        "every group arrived (or --steps ran out), and write it. The learners are "
        "ringed in black, with their outcome and step; a legend explains the "
        "marks.",
        formatter_class=_Help,
    )
    _episode_args(d)
    d.add_argument("--fps", type=_gif_fps, default=15, help="frame rate, 1 to 100")
    d.add_argument(
        "--out",
        type=_frames_out,
        default="demo.gif",
        help="output: .gif, .mp4 (needs imageio-ffmpeg) or .png (a strip of frames)",
    )
    d.add_argument("--no-legend", action="store_true", help="draw no legend")
    d.set_defaults(func=cmd_demo)

    rec = sub.add_parser(
        "record",
        help="record a whole crossing as JSON, for the docs' episode viewer",
        description="Run a crossing as segswarm demo does and write every kept "
        "step's positions, the groups, goals, learners and their outcomes as "
        "JSON (format segswarm-episode/1); docs/_static/viewer.js plays it.",
        formatter_class=_Help,
    )
    _episode_args(rec)
    rec.add_argument(
        "--out", type=_json_out, default="episode.json", help="output .json file"
    )
    rec.set_defaults(func=cmd_record, every=1)

    b = sub.add_parser(
        "bench",
        help="time full env steps (steps/s) at several setups",
        description="Time full env steps (one learner, random actions, the "
        "scripted swarm, physics and sensing) at each setup.",
        formatter_class=_Help,
    )
    b.add_argument(
        "--sizes",
        type=_sizes,
        default="10r×8g,25r×8g",
        help="comma list of setups ROBOTSr×GROUPSg (10r×8g: 10 robots per "
        "group × 8 groups; ASCII 10rx8g)",
    )
    b.add_argument(
        "--steps", type=_positive_int, default=300, help="timed steps per setup"
    )
    b.add_argument(
        "--policy",
        default="fl-orca",
        choices=_policy_names(),
        metavar="NAME",
        help="scripted policy: " + ", ".join(_policy_names()),
    )
    b.add_argument(
        "--json",
        type=_file_out,
        default=None,
        help="also write the results to this JSON file",
    )
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser(
        "swarm-report",
        help="quality of the scripted swarm over the paper grid",
        description="Run the scripted swarm alone (no learner) on every setup "
        "of the grid and tabulate how well it keeps groups apart; the columns "
        "are explained under the table.",
        formatter_class=_Help,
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
        help="policies to compare, comma list of: " + ", ".join(_policy_names()),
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
        help="run the baselines' experiment presets (single-learner and MARL "
        "studies); see segswarm experiment --help",
        add_help=False,
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``segswarm`` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["experiment"]:
        return cmd_experiment(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, TypeError, OSError) as exc:
        # Bad values the parser cannot see (a config field out of range, an
        # unwritable output): one line, no traceback.
        parser.exit(2, f"segswarm {args.command}: error: {exc}\n")
    return 2


__all__ = ["HelpFormatter", "build_parser", "main"]


if __name__ == "__main__":
    raise SystemExit(main())
