r"""Every study's rows as marl-eval JSON, the format BenchMARL and Mava write.

marl-eval (Gorsane et al. 2022) reads raw results as
``{environment: {task: {algorithm: {run: {step: {...}, "absolute_metrics":
{...}}}}}}``, every metric a list with one value per evaluation episode. Each
table of a results database maps onto it:

=============  ====================================  ==========================
table          task                                  algorithm
=============  ====================================  ==========================
``runs``       ``TESTSETUP-SENSING`` (``5x2-local``)  ``POLICY@TRAINSETUP``
``suite_runs`` ``TASK-SETUP`` (``-train`` for the      ``POLICY``
               training split's rows)
``marl_runs``  ``TESTTEAM-TEAMMATES``                  ``POLICY@TRAINTEAM``
=============  ====================================  ==========================

(a policy that is not trained drops the ``@...``). The environment is
``segswarm-PRESET``, the run ``run_R`` of training repetition R, and each run
holds one step, ``step_0`` (``step_count``: the learner's training frames, 0
for a policy that does not train), and the same values as
``absolute_metrics``: ``success``, 1 or 0 per test episode (per learner and
episode for a team), and for a team ``team_success`` per episode (every
learner of the team succeeded). Only valid rows are exported
(:meth:`baselines.engine.results.Table.problems`)::

    python -m baselines marl-eval --db docs/results/suite-v1/suite.sqlite \
        --out results/suite-marl-eval.json
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.common import atomic_write
from baselines.engine.results import Table, read_rows, split_rows
from baselines.scoring.outcomes import parse_outcomes
from baselines.studies.marl.study import MARL_RUNS
from baselines.studies.suite.study import SUITE_RUNS
from baselines.studies.tables import RUNS
from segswarm.sim.outcomes import Outcome

NO_TRAINING = "-"


def _trained(policy: str, train: str) -> str:
    return policy if train == NO_TRAINING else f"{policy}@{train}"


def _single(row: Mapping[str, Any]) -> dict[str, list[int]]:
    codes = parse_outcomes(row["outcomes"])
    return {"success": [int(c == Outcome.SUCCESS) for c in codes]}


def _team(row: Mapping[str, Any]) -> dict[str, list[int]]:
    episodes = parse_outcomes(row["outcomes"])
    return {
        "success": [int(c == Outcome.SUCCESS) for ep in episodes for c in ep],
        "team_success": [int(all(c == Outcome.SUCCESS for c in ep)) for ep in episodes],
    }


#: table -> (task and algorithm of a row, its metrics).
LAYOUT: dict[
    str,
    tuple[
        Table,
        Callable[[Mapping[str, Any]], tuple[str, str]],
        Callable[[Mapping[str, Any]], dict[str, list[int]]],
    ],
] = {
    "runs": (
        RUNS,
        lambda r: (
            f"{r['test_setup']}-{r['sensing']}",
            _trained(r["policy"], r["train_setup"]),
        ),
        _single,
    ),
    "suite_runs": (
        SUITE_RUNS,
        lambda r: (
            f"{r['task']}-{r['setup']}" + ("" if r["split"] == "test" else "-train"),
            r["policy"],
        ),
        _single,
    ),
    "marl_runs": (
        MARL_RUNS,
        lambda r: (
            f"{r['test_team']}-{r['teammates']}",
            _trained(r["policy"], r["train_team"]),
        ),
        _team,
    ),
}


def _tables(db: str | Path) -> list[str]:
    import sqlite3

    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        names = {r[0] for r in con.execute("SELECT name FROM sqlite_master")}
    finally:
        con.close()
    return [t for t in LAYOUT if t in names]


def marl_eval(db: str | Path, preset: str | None = None) -> dict[str, Any]:
    """The valid rows of every study table of ``db`` (of ``preset``) as marl-eval."""
    out: dict[str, Any] = {}
    for name in _tables(db):
        table, key, metrics = LAYOUT[name]
        rows, _ = split_rows(table, read_rows(db, table, preset))
        for r in rows:
            task, algorithm = key(r)
            values = metrics(r)
            run = {
                "step_0": {"step_count": int(r.get("train_frames") or 0), **values},
                "absolute_metrics": values,
            }
            runs = out.setdefault(f"segswarm-{r['preset']}", {}).setdefault(task, {})
            runs.setdefault(algorithm, {})[f"run_{r['repetition']}"] = run
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write a results database as marl-eval JSON."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines marl-eval",
        description="Write a results database's rows as marl-eval JSON.",
    )
    parser.add_argument("--db", required=True, help="SQLite results database")
    parser.add_argument("--out", required=True, help="the JSON file to write")
    parser.add_argument("--preset", default=None, help="only this preset's rows")
    args = parser.parse_args(argv)
    data = marl_eval(args.db, args.preset)
    if not data:
        raise SystemExit(f"error: no valid rows in {args.db}")
    text = json.dumps(data, indent=1) + "\n"

    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    atomic_write(Path(args.out), write)
    runs = sum(
        len(r) for env in data.values() for t in env.values() for r in t.values()
    )
    print(f"wrote {args.out}: {len(data)} presets, {runs} runs")
    return 0
