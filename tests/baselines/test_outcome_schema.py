"""Results databases written before the obstacle outcome stay valid and resumable.

A row of an older database has no ``obstacle`` column (or NULL in it once
:meth:`~baselines.engine.results.Table.create` added it): it holds 0 obstacle episodes,
is valid, is not redone, and the reports count it so.
"""

import dataclasses
import shutil
import sqlite3
from pathlib import Path

import pytest

from baselines.engine import results
from baselines.studies.marl.study import MARL_RUNS
from baselines.studies.paper import report as analysis
from baselines.studies.paper.study import RUNS, STUDY

ROOT = Path(__file__).resolve().parents[2]


def old_schema(table):
    """``table`` as it was before the obstacle column."""
    return dataclasses.replace(
        table,
        columns=tuple(c for c in table.columns if c[0] != "obstacle"),
        required=tuple(n for n in table.required if n != "obstacle"),
        check=None,
        defaults={},
    )


ROW = {
    "preset": "tiny",
    "train_setup": "-",
    "repetition": 1,
    "test_setup": "5x2",
    "sensing": "local",
    "policy": "goal",
    "episodes": 3,
    "success": 1,
    "collision": 1,
    "lost": 0,
    "captured": 0,
    "timeout": 1,
    "mean_steps": 999.0,
    "mean_return": 1.0,
    "mean_segregated": 1.0,
    "eval_seed": 0,
    "outcomes": "[1, 2, 5]",
}


def test_an_old_row_reads_as_no_obstacle_episode_and_is_not_redone(tmp_path):
    db = tmp_path / "old.sqlite"
    con = sqlite3.connect(db)
    old_schema(RUNS).create(con)
    assert old_schema(RUNS).insert(con, ROW)
    con.close()
    assert "obstacle" not in {
        r[1] for r in sqlite3.connect(db).execute("PRAGMA table_info(runs)")
    }
    # A report reads it read-only: the column is absent, the row valid, 0.
    rows = results.read_rows(db, RUNS)
    good, bad = results.split_rows(RUNS, rows)
    assert bad == [] and [r["obstacle"] for r in good] == [0]
    text = analysis.markdown_tables(analysis.aggregate(good))
    assert "timeout %" in text and "obstacle" not in text
    # A resumed study adds the column (old rows read 0) and keeps the row done.
    con = results.connect(db, STUDY.tables)
    assert con.execute("SELECT obstacle FROM runs").fetchall() == [(0,)]
    assert RUNS.scan(con, "tiny") == []
    assert RUNS.key_of(ROW) in RUNS.done_keys(con, "tiny")
    # An explicit NULL (a writer of the old code after the ALTER) reads 0 too.
    con.execute("UPDATE runs SET obstacle = NULL")
    assert RUNS.scan(con, "tiny") == []
    con.close()
    assert results.read_rows(db, RUNS)[0]["obstacle"] == 0


def test_obstacle_counts_are_checked_once_there(tmp_path):
    row = {**ROW, "episodes": 4, "obstacle": 1, "outcomes": "[1, 2, 5, 6]"}
    assert RUNS.problems(row) == []
    assert RUNS.problems({**row, "obstacle": 0, "timeout": 2}) == [
        "outcomes disagrees with the outcome counts"
    ]
    # A code-6 episode in a row that counts none is caught, default or not.
    wrong = {k: v for k, v in row.items() if k != "obstacle"}
    assert RUNS.problems({**wrong, "timeout": 2}) == [
        "outcomes disagrees with the outcome counts"
    ]
    full = {"explored_states": None, "train_fps": None, **row}
    cells = analysis.aggregate([full])
    assert "obstacle %" in analysis.markdown_tables(cells)


@pytest.mark.parametrize(
    ("path", "table"),
    [
        ("docs/results/paper-small-v1/segswarm.sqlite", RUNS),
        ("docs/results/paper-small/segswarm.sqlite", RUNS),
        ("docs/results/marl/segswarm.sqlite", MARL_RUNS),
    ],
)
def test_stored_databases_stay_valid(tmp_path, path, table):
    db = tmp_path / "copy.sqlite"
    shutil.copy(ROOT / path, db)
    rows = results.read_rows(db, table)
    good, bad = results.split_rows(table, rows)
    assert rows and bad == [] and {r["obstacle"] for r in good} == {0}
    con = sqlite3.connect(db)
    table.create(con)  # what a resumed study does first
    presets = {r["preset"] for r in rows}
    assert all(table.scan(con, p) == [] for p in presets)
    con.close()
