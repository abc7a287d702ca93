"""The command line over every experiment preset: run it, resume it, report it.

Each preset belongs to one study - the paper's single-learner grid
(:mod:`baselines.studies.paper.study`: ``tiny``, ``quick``, ``paper-small``, ``paper``)
or the multi-agent study (:mod:`baselines.studies.marl.study`: ``marl-tiny``, ``marl``)
or
the task-suite study (:mod:`baselines.studies.suite.study`: ``suite-tiny``,
``suite-quick``, ``suite``, ``suite-adhoc``, ``suite-maps``, ``suite-rest``,
``suite-full``, ``ablation-ppo-entropy``, ``ablation-ppo-entropy-decay``,
``ablation-ppo-lr``, ``ablation-ddqn-best``) - and runs on the
one experiment engine
(:mod:`baselines.engine.grid`): train, test,
write ``OUT/segswarm.sqlite``, then print the study's tables and write them
with the figures into ``OUT``::

    python -m baselines run --preset quick --out results/quick
    python -m baselines run --preset marl --out results/marl --workers 2
    python -m baselines run --preset paper --ray --out results/paper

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
import re
import signal
import sys
import textwrap
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines import progress
from baselines.engine import grid, leases, results
from baselines.studies.marl import presets as marl_presets
from baselines.studies.marl import report as marl_report
from baselines.studies.marl import study as marl_study
from baselines.studies.paper import report as analysis
from baselines.studies.paper import study as paper_study
from baselines.studies.suite import presets as suite_presets
from baselines.studies.suite import report as suite_report
from baselines.studies.suite import study as suite_study
from segswarm.helpformat import HelpFormatter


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
        for name, preset in marl_presets.MARL_PRESETS.items()
    )
    out.update(
        (name, Entry(suite_study.STUDY, preset, suite_report.report))
        for name, preset in suite_presets.SUITE_PRESETS.items()
    )
    return out


def build_parser(
    prog: str = "python -m baselines run",
) -> argparse.ArgumentParser:
    """The argument parser of ``python -m baselines run`` (or ``prog``)."""
    parser = argparse.ArgumentParser(
        prog=prog,
        formatter_class=HelpFormatter,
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
        + ", ".join(sorted(marl_presets.MARL_PRESETS))
        + "; task suite: "
        + ", ".join(sorted(suite_presets.SUITE_PRESETS))
        + " (default: quick)",
    )
    parser.add_argument("--out", default=None, help="output folder (results/PRESET)")
    parser.add_argument(
        "--db",
        default=None,
        help="SQLite path (OUT/segswarm.sqlite); the learners are kept beside it, "
        "in checkpoints/ of its folder",
    )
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
        "--only",
        action="append",
        default=[],
        metavar="PATTERN",
        help="run only the tasks whose training cell (the suite's TASK:SETUP, "
        "the paper's training setup, a MARL team) or policy matches this shell "
        "pattern, e.g. 'unassisted:*' (repeatable; the rest stays to do)",
    )
    parser.add_argument(
        "--on-mismatch",
        choices=grid.ON_MISMATCH,
        default="retrain",
        help="a saved learner that does not match its task (another preset, "
        "config or seed; a foreign or broken file): retrain it, or stop with an "
        "error naming the file and the fields",
    )
    parser.add_argument(
        "--lease-seconds",
        type=float,
        default=leases.SECONDS,
        help="lifetime of this runner's task leases, renewed while it runs: "
        "another host's runner takes a task over that long after this one dies",
    )
    parser.add_argument(
        "--no-report", action="store_true", help="skip the tables and figures"
    )
    parser.add_argument(
        "--full-tables",
        action="store_true",
        help="print every table as Markdown (default: the first table as "
        "plain text; all of them are in OUT's results file either way)",
    )
    return parser


def _written(out: Path, db: Path, since: float) -> list[Path]:
    """The database, and every file modified since ``since`` in ``out``.

    The learners' folder beside the database counts as in ``out``.
    """
    found = {
        p
        for folder in (out, db.parent / "checkpoints")
        for p in folder.rglob("*")
        if p.is_file() and p.stat().st_mtime >= since - 1
    }
    files = [db, *sorted(found - {db})]
    return [p for p in files if not p.name.endswith(("-wal", "-shm", "-journal"))]


def terminal_view(markdown: str, sections: int = 1) -> str:
    """The first ``sections`` tables of a report as aligned plain text.

    Bold cells become ``[82]``, ``LEARNER@S`` headers are shortened to ``S`` (said
    in a line above), columns are aligned with single spaces, prose is wrapped at
    100 columns; the rest of the report is in its results file.
    """
    out: list[str] = []
    seen = 0
    table: list[list[str]] = []

    def flush() -> None:
        if not table:
            return
        widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
        for row in table:
            cells = [row[0].ljust(widths[0])]
            cells += [c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)]
            out.append(" ".join(cells).rstrip())
        table.clear()

    for line in markdown.splitlines():
        if line.startswith("### "):
            flush()
            seen += 1
            if seen > sections:
                break
            out.append(line[4:])
            continue
        if line.startswith("|"):
            cells = [_unbold(c.strip()) for c in line.strip("|").split("|")]
            if all(set(c) <= {"-", " "} for c in cells):
                continue
            trained = [c.split("@")[0] for c in cells if re.fullmatch(r"[\w-]+@.+", c)]
            if not table and trained:
                out.append(f"{trained[0]} columns: the learner trained on that setup")
                cells = [c.removeprefix(f"{trained[0]}@") for c in cells]
            table.append(cells)
        elif seen <= sections:
            flush()
            text = _unbold(line).replace("`", "")
            out += textwrap.wrap(text, 100) or [""]
    flush()
    rest = seen > sections
    if rest:
        out.append("(more tables in the results file, or run with --full-tables)")
    return "\n".join(out).strip() + "\n"


def _unbold(text: str) -> str:
    return re.sub(r"\*\*(.+?)\*\*", r"[\1]", text)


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


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: run a preset end to end and print its tables."""
    args = (build_parser(prog) if prog else build_parser()).parse_args(argv)
    entry = entries()[args.preset]
    _require_training_extra()
    # Imports torch: only once it is known to be there.
    from baselines.learners.nets import CheckpointNotSaved

    progress.plain_torchrl_logs()
    out = Path(args.out or f"results/{args.preset}")
    db = Path(args.db) if args.db else out / grid.DB_NAME
    t0 = time.perf_counter()
    started = time.time()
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
            only=args.only,
        )
        print(
            f"[{args.preset}] {stats} in {time.perf_counter() - t0:.0f} s",
            file=sys.stderr,
        )
        if not args.no_report:
            text = entry.report(db, out, preset=args.preset)
            print(text if args.full_tables else terminal_view(text))
        print(
            progress.written_summary(_written(out, db, started), args.preset),
            file=sys.stderr,
        )
    except (
        results.NotAResultsDatabase,
        results.DatabaseWriteError,
        CheckpointNotSaved,
    ) as err:
        # Each message names the file and what is wrong: a traceback buries it.
        raise SystemExit(f"error: {err}") from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
