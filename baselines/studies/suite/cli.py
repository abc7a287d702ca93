r"""The task suite's commands: floors, their tables, the study's pages and checks.

Run through the one command line (:mod:`baselines.cli`)::

    python -m baselines floors --task all --episodes 30 --out results/suite
    python -m baselines table --db results/suite/floors.sqlite --preset floors-e30-s1000
    python -m baselines store --db results/suite/floors.sqlite --preset floors-e30-s1000
    python -m baselines report --db results/suite/segswarm.sqlite --out DIR
    python -m baselines standard --db DB --out DIR   # every standard preset
    python -m baselines ablation --db DB --base suite --variant NAME
    python -m baselines retest --db DB --preset suite --mode greedy
    python -m baselines curves --db DB --preset suite-rest --out DIR

(``python -m baselines.suite COMMAND`` is the former spelling, kept for one
release.) The measurements themselves are in :mod:`baselines.studies.suite.floors`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.common import Setup
from baselines.studies.suite.floors import (
    FIRST_SEED,
    floor_cells,
    floors_preset,
    format_outcomes,
    format_table,
    load_results,
    stored_scores,
    write_results,
)
from segswarm.tasks import SCORES_FILE

#: The database a ``floors`` run writes in its ``--out`` folder.
FLOORS_DB = "floors.sqlite"


def cmd_floors(args: argparse.Namespace) -> int:
    """Measure every missing cell on the engine: rows in ``DIR/floors.sqlite``.

    The cells are the runs of a floors preset
    (:func:`~baselines.studies.suite.floors.floors_preset`) of the suite study,
    planned, leased and resumed as every study's are.
    """
    from baselines.engine import grid
    from baselines.studies.suite.study import STUDY

    setups = (
        [Setup.from_input(s).name for s in args.setups.split(",")]
        if args.setups
        else None
    )
    preset = floors_preset(args.task.split(","), setups, args.episodes, args.seed)
    db = Path(args.out) / FLOORS_DB
    stats = grid.run(STUDY, preset, args.out, db=db, workers=args.workers)
    print(f"[{preset.name}] {stats} -> {db}", file=sys.stderr)
    cells = [
        c
        for c in floor_cells(db, preset.name)
        if (c["task"], c["setup"]) in set(preset.cells)
    ]
    print(format_table(cells))
    return 0


def _cells(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The cells ``--db`` (a floors preset's rows) or ``--results`` names."""
    if bool(args.db) == bool(args.results):
        raise SystemExit("error: give one of --db (with --preset) or --results")
    if args.db:
        cells = floor_cells(args.db, args.preset)
        if not cells:
            raise SystemExit(f"error: no rows of preset {args.preset!r} in {args.db}")
        return cells
    stored: list[dict[str, Any]] = load_results(Path(args.results))["cells"]
    return stored


def cmd_store(args: argparse.Namespace) -> int:
    """Write the floors and ceilings of a floors run into the package."""
    import segswarm

    cells = _cells(args)
    target = Path(args.to or Path(segswarm.__file__).parent / SCORES_FILE)
    write_results(target, stored_scores({"cells": cells}, args.note))
    print(f"wrote {target}: {len(cells)} cells")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    """Print the Markdown table of a floors run (and how episodes ended)."""
    cells = _cells(args)
    print(format_table(cells))
    if args.outcomes:
        print()
        print(format_outcomes(cells))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Write the suite study's results pages (:mod:`baselines.studies.suite.report`)."""
    from baselines.studies.suite.report import report

    print(report(args.db, args.out, args.preset))
    return 0


def cmd_standard(args: argparse.Namespace) -> int:
    """The standard pages and overview (:mod:`baselines.studies.suite.overview`)."""
    from baselines.studies.suite.overview import report_standard

    print(report_standard(args.db, args.out))
    return 0


def cmd_ablation(args: argparse.Namespace) -> int:
    """An ablation preset against its base (:mod:`baselines.studies.suite.ablation`)."""
    from baselines.studies.suite.ablation import report_ablation

    print(report_ablation(args.db, args.base, args.variant, args.out))
    return 0


def cmd_retest(args: argparse.Namespace) -> int:
    """Re-test a preset's kept learners (:mod:`baselines.studies.suite.retest`)."""
    import torch

    from baselines.studies.suite.retest import retest, retested_preset

    torch.set_num_threads(1)  # a small network, one observation per call
    tasks = [t for t in args.task.split(",") if t]
    n = retest(args.db, args.preset, args.mode, tasks)
    print(f"{n} rows of {retested_preset(args.preset, args.mode)} written")
    return 0


def cmd_curves(args: argparse.Namespace) -> int:
    """A preset's learners' training curves (:mod:`baselines.studies.suite.curves`)."""
    from baselines.studies.suite.curves import backfill, report_curves

    if (args.task or args.policy) and not args.backfill:
        print(
            "note: --task and --policy choose what --backfill trains; the page "
            "covers every learner of the preset"
        )
    if args.backfill:
        tasks = [t for t in args.task.split(",") if t]
        policies = [p for p in args.policy.split(",") if p]
        done = backfill(args.db, args.preset, tasks, policies)
        matched = sum(done.values())
        print(f"{len(done)} learners trained again, {matched} with equal weights")
    print(report_curves(args.db, args.preset, args.out))
    return 0


#: ``baselines.studies.suite.retest.MODES``, spelled out: that module imports torch,
#: the parser must not (a test checks that they agree).
RETEST_MODES = ("epsilon", "greedy", "sample")


def _floors_source(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--db", default="", help=f"a floors database ({FLOORS_DB})")
    parser.add_argument(
        "--preset",
        default=f"floors-e30-s{FIRST_SEED}",
        help="the floors preset of --db (floors-e<EPISODES>-s<SEED>)",
    )
    parser.add_argument("--results", default="", help="or a floors.json (older runs)")


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m baselines.suite`` argument parser."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("floors", help="measure floors and ceilings")
    f.add_argument("--task", default="all", help="task names, commas, or all")
    f.add_argument("--setups", default="", help="setups, commas (default: the task's)")
    f.add_argument("--episodes", type=int, default=30, help="episodes per cell")
    f.add_argument(
        "--seed", type=int, default=FIRST_SEED, help="base seed of the episodes"
    )
    f.add_argument("--out", required=True, help=f"output folder ({FLOORS_DB})")
    f.add_argument(
        "--workers", type=int, default=1, help="local processes (0: this process)"
    )
    f.set_defaults(func=cmd_floors)
    t = sub.add_parser("table", help="print the table of a floors run")
    _floors_source(t)
    t.add_argument(
        "--outcomes", action="store_true", help="also how the episodes ended"
    )
    t.set_defaults(func=cmd_table)
    s = sub.add_parser("store", help="store floors and ceilings in the package")
    _floors_source(s)
    s.add_argument("--to", default=None, help="target (default: the package's)")
    s.add_argument("--note", default="", help="provenance note stored with them")
    s.set_defaults(func=cmd_store)
    r = sub.add_parser("report", help="results pages of a suite study's database")
    r.add_argument("--db", required=True, help="SQLite results database")
    r.add_argument("--out", required=True, help="folder for the pages")
    r.add_argument("--preset", default=None, help="only this preset's rows")
    r.set_defaults(func=cmd_report)
    a = sub.add_parser(
        "standard", help="the standard presets' pages and the suite's overview"
    )
    a.add_argument("--db", required=True, help="SQLite results database")
    a.add_argument("--out", required=True, help="folder of the overview and pages")
    a.set_defaults(func=cmd_standard)
    b = sub.add_parser("ablation", help="an ablation preset against its base preset")
    b.add_argument("--db", required=True, help="SQLite results database")
    b.add_argument("--base", required=True, help="the base preset, e.g. suite")
    b.add_argument("--variant", required=True, help="the ablation preset")
    b.add_argument("--out", default=None, help="write the page here (Markdown)")
    b.set_defaults(func=cmd_ablation)
    rt = sub.add_parser(
        "retest", help="re-test a preset's kept learners, acting another way"
    )
    rt.add_argument("--db", required=True, help="SQLite results database")
    rt.add_argument("--preset", required=True, help="the preset whose learners")
    rt.add_argument(
        "--mode",
        required=True,
        choices=RETEST_MODES,
        help="greedy, sample: PPO's learners; epsilon: Double DQN's, epsilon-greedy "
        "at its final exploration rate",
    )
    rt.add_argument("--task", default="", help="only these tasks, commas")
    rt.set_defaults(func=cmd_retest)
    c = sub.add_parser("curves", help="a preset's kept learners' training curves")
    c.add_argument("--db", required=True, help="SQLite results database")
    c.add_argument("--preset", required=True, help="the preset whose learners")
    c.add_argument("--out", required=True, help="folder for the page and figures")
    c.add_argument(
        "--backfill",
        action="store_true",
        help="first train learners kept without a curve again (their recorded "
        "config) and store the curve where the weights match",
    )
    c.add_argument("--task", default="", help="backfill only these tasks, commas")
    c.add_argument("--policy", default="", help="backfill only these learners, commas")
    c.set_defaults(func=cmd_curves)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module doc)."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))
