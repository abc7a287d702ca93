"""The command line over every experiment preset: run it, resume it, report it.

Each preset belongs to one study - the paper's single-learner grid
(:mod:`baselines.paper_study`: ``tiny``, ``quick``, ``paper-small``, ``paper``) or
the multi-agent study (:mod:`baselines.marl_study`: ``marl-tiny``, ``marl``) -
and runs on the one experiment engine (:mod:`baselines.grid`): train, test,
write ``OUT/segswarm.sqlite``, then print the study's tables and write them
with the figures into ``OUT``::

    python -m baselines.experiment --preset quick --out results/quick
    python -m baselines.experiment --preset marl --out results/marl --workers 2
    python -m baselines.experiment --preset paper --ray --out results/paper

``--workers N`` runs N tasks at once on a local process pool (0: in this
process); ``--ray [ADDRESS]`` sends them to a Ray cluster instead (the ``[ray]``
extra; a bare ``--ray`` reads ``RAY_ADDRESS`` or finds the cluster ``ray
start`` runs here, ``local`` starts a private one; the driver's code is shipped
with the job, so every node needs only the dependencies, ``[train,ray]``). A killed
run resumes where it stopped when the same command is run again - even after
``kill -9`` - and several runners may share one ``--db``: each task runs once,
leased by the runner that runs it.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines import (
    analysis,
    grid,
    leases,
    marl_report,
    marl_study,
    paper_study,
    results,
)


@dataclass(frozen=True)
class Entry:
    """A preset, the study it belongs to, and that study's report."""

    study: grid.Study
    preset: Any
    report: Callable[..., str]


def entries() -> dict[str, Entry]:
    """Every preset of every study, by name."""
    out = {
        name: Entry(paper_study.STUDY, preset, analysis.report)
        for name, preset in paper_study.PRESETS.items()
    }
    out.update(
        (name, Entry(marl_study.STUDY, preset, marl_report.report))
        for name, preset in marl_study.MARL_PRESETS.items()
    )
    return out


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m baselines.experiment``."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines.experiment",
        description="Run an experiment preset end to end (resumable): train, "
        "test, store the rows in SQLite, print and write the tables and figures.",
    )
    parser.add_argument(
        "--preset",
        default="quick",
        choices=sorted(entries()),
        help="single-learner grids: "
        + ", ".join(sorted(paper_study.PRESETS))
        + "; multi-agent studies: "
        + ", ".join(sorted(marl_study.MARL_PRESETS))
        + " (default: quick)",
    )
    parser.add_argument("--out", default=None, help="output folder (results/PRESET)")
    parser.add_argument("--db", default=None, help="SQLite path (OUT/segswarm.sqlite)")
    parser.add_argument(
        "--workers", type=int, default=1, help="local processes (0: this process)"
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const="auto",
        default=None,
        metavar="ADDRESS",
        help="run on a Ray cluster: HOST:PORT of its head, 'auto' (the default: "
        "RAY_ADDRESS, else the cluster 'ray start' runs here) or 'local' (a "
        "private Ray for this run)",
    )
    parser.add_argument(
        "--max-tasks", type=int, default=None, help="stop after N tasks (partial run)"
    )
    parser.add_argument(
        "--on-mismatch",
        choices=grid.ON_MISMATCH,
        default="retrain",
        help="a saved learner that does not match its task (another preset, "
        "config or seed; a foreign or broken file): retrain it, or stop with an "
        "error naming the file and the fields (default: retrain)",
    )
    parser.add_argument(
        "--lease-seconds",
        type=float,
        default=leases.SECONDS,
        help="lifetime of this runner's task leases, renewed while it runs: "
        "another host's runner takes a task over that long after this one dies "
        f"(default: {leases.SECONDS:.0f})",
    )
    parser.add_argument(
        "--no-report", action="store_true", help="skip the tables and figures"
    )
    return parser


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _require_training_extra() -> None:
    try:
        import tensordict  # noqa: F401 - only probing that [train] is installed
        import torch  # noqa: F401
        import torchrl  # noqa: F401
    except ImportError as err:
        raise SystemExit(
            f"the experiments train torch learners: pip install -e '.[train]' "
            f"(import failed: {err})"
        ) from None


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run a preset end to end and print its tables."""
    args = build_parser().parse_args(argv)
    entry = entries()[args.preset]
    _require_training_extra()
    out = Path(args.out or f"results/{args.preset}")
    db = Path(args.db) if args.db else out / grid.DB_NAME
    t0 = time.perf_counter()
    # A kill (SIGTERM) stops the workers and keeps every committed row, as Ctrl-C.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        stats = grid.run(
            entry.study,
            entry.preset,
            out,
            db=db,
            workers=args.workers,
            ray_address=args.ray,
            max_tasks=args.max_tasks,
            on_mismatch=args.on_mismatch,
            lease_seconds=args.lease_seconds,
        )
        print(
            f"[{args.preset}] {stats} in {time.perf_counter() - t0:.0f} s",
            file=sys.stderr,
        )
        if not args.no_report:
            print(entry.report(db, out, preset=args.preset))
    except results.NotAResultsDatabase as err:
        raise SystemExit(f"error: {err}") from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
