"""The results database knows its schema: a version stamp, refusals, loud inserts.

* A new database is stamped with :data:`~baselines.engine.results.SCHEMA_VERSION`
  (SQLite's ``user_version``); one without a stamp whose tables match is of
  version 1, stamped when a study opens it to write, never when a report
  reads it (the stored databases under ``docs/results`` stay as they are).
* Another version, or a table that differs - a column of its own, another
  type, another ``NOT NULL``, another key - is refused with the file and the
  differences named, before anything is written; reports refuse it too.
* An insert passes over a row of the same key only: any other constraint it
  breaks raises.
"""

from __future__ import annotations

import hashlib
import io
import re
import shutil
import sqlite3
from pathlib import Path

import pytest

from baselines.common import Setup
from baselines.engine import grid, results
from baselines.studies.paper import study as paper_study
from baselines.studies.suite.study import SUITE_RUNS

ROOT = Path(__file__).resolve().parents[2]
RUNS = paper_study.RUNS
STUDY = paper_study.STUDY
STORED = ROOT / "docs/results/suite-v1/suite.sqlite"
SMALL = results.Table(
    "things",
    (("preset", "TEXT"), ("name", "TEXT"), ("value", "REAL")),
    ("preset", "name"),
)
TOY = paper_study.Preset(  # heuristics only: a run takes a second
    name="toy",
    train_setups=(),
    test_setups=(Setup(5, 1),),
    repetitions=1,
    episodes=1,
    heuristics=("random",),
    heuristic_sensings=("local",),
)


def user_version(db):
    with sqlite3.connect(db) as con:
        return con.execute("PRAGMA user_version").fetchone()[0]


def runs_table(db, columns=None, key=None):
    """A ``runs`` table as some other version would have written it."""
    cols = columns if columns is not None else list(RUNS.columns)
    sql = ", ".join(f"{n} {t}" for n, t in cols)
    with sqlite3.connect(db) as con:
        con.execute(f"CREATE TABLE runs ({sql}, UNIQUE ({', '.join(key or RUNS.key)}))")
    return db.read_bytes()


def test_a_new_database_is_stamped_with_the_schema_version(tmp_path):
    db = tmp_path / "new.sqlite"
    results.connect(db, [SMALL]).close()
    assert user_version(db) == results.SCHEMA_VERSION == 1


def test_a_stored_database_is_version_1_read_unstamped_and_stamped_on_write(
    tmp_path,
):
    # The stored database was written unstamped (before schema versions) and
    # is stamped by the first run that writes to it; an unstamped copy of it,
    # as it was before the later columns (its rows from before eval_protocol,
    # that column dropped), stands for every database of that age.
    later = {"eval_protocol"}
    assert user_version(STORED) in (0, 1)
    old = tmp_path / "old.sqlite"
    shutil.copy(STORED, old)
    with sqlite3.connect(old) as con:
        have = {r[1] for r in con.execute("PRAGMA table_info(suite_runs)")}
        if "eval_protocol" in have:
            con.execute("DELETE FROM suite_runs WHERE eval_protocol IS NOT NULL")
            con.execute("ALTER TABLE suite_runs DROP COLUMN eval_protocol")
        con.execute("PRAGMA user_version = 0")
    con.close()
    with sqlite3.connect(old) as con:
        con.execute("VACUUM")
    con.close()
    digest = hashlib.sha256(old.read_bytes()).hexdigest()
    rows = results.read_rows(old, SUITE_RUNS)
    assert rows and user_version(old) == 0
    assert all(later.isdisjoint(r) for r in rows)
    assert hashlib.sha256(old.read_bytes()).hexdigest() == digest  # untouched
    copy = tmp_path / "suite.sqlite"
    shutil.copy(old, copy)
    results.connect(copy, [SUITE_RUNS]).close()
    assert user_version(copy) == 1
    # the write added the later, nullable column: NULL in every stored row,
    # the rest as it was, and as the stored database holds those rows
    migrated = results.read_rows(copy, SUITE_RUNS)
    assert {r["eval_protocol"] for r in migrated} == {None}
    assert [{k: v for k, v in r.items() if k not in later} for r in migrated] == rows
    stored_old = [
        {k: v for k, v in r.items() if k not in later}
        for r in results.read_rows(STORED, SUITE_RUNS)
        if r.get("eval_protocol") is None
    ]
    assert stored_old == rows


def test_a_newer_schema_version_is_refused_by_runs_and_reports(tmp_path):
    db = tmp_path / "newer.sqlite"
    results.connect(db, STUDY.tables).close()
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA user_version = 2")
    before = db.read_bytes()
    msg = f"{db} is a results database of schema version 2 (a newer segswarm"
    with pytest.raises(results.SchemaMismatch, match=re.escape(msg)):
        grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    with pytest.raises(results.SchemaMismatch, match=re.escape(msg)):
        results.read_rows(db, RUNS)
    assert db.read_bytes() == before


@pytest.mark.parametrize(
    ("change", "told"),
    [
        (
            {"columns": [*RUNS.columns, ("extra", "INTEGER NOT NULL")]},
            "column extra INTEGER NOT NULL is not this version's",
        ),
        (
            {"key": [k for k in RUNS.key if k != "policy"]},
            "its key is (preset, train_setup, repetition, test_setup, sensing) "
            "(this version: (preset, train_setup, repetition, test_setup, sensing, "
            "policy))",
        ),
        (
            {
                "columns": [
                    (n, "TEXT" if n == "episodes" else t) for n, t in RUNS.columns
                ]
            },
            "episodes is TEXT (this version: INTEGER)",
        ),
        (
            {
                "columns": [
                    (n, "INTEGER NOT NULL" if n == "episodes" else t)
                    for n, t in RUNS.columns
                ]
            },
            "episodes is INTEGER NOT NULL (this version: INTEGER)",
        ),
    ],
    ids=["extra NOT NULL column", "older key", "TEXT episodes", "NOT NULL episodes"],
)
def test_a_table_of_another_schema_is_refused_naming_the_difference(
    tmp_path, change, told
):
    db = tmp_path / "other.sqlite"
    before = runs_table(db, **change)
    msg = f"{db} is not a results database of this version"
    with pytest.raises(results.SchemaMismatch, match=re.escape(msg)) as raised:
        grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    assert f"table runs: {told}" in str(raised.value)
    assert db.read_bytes() == before  # no row, no lease, no stamp
    with pytest.raises(results.SchemaMismatch, match=re.escape(told)):
        results.read_rows(db, RUNS)


def test_a_leases_table_of_another_schema_is_refused(tmp_path):
    db = tmp_path / "leases.sqlite"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE leases (task TEXT PRIMARY KEY, owner TEXT NOT NULL)")
    with pytest.raises(results.SchemaMismatch) as raised:
        results.connect(db, [SMALL])
    text = str(raised.value)
    assert "table leases: column host is missing and, NOT NULL, cannot be added" in text


def test_the_command_line_names_the_columns_that_differ(tmp_path):
    pytest.importorskip("torchrl")
    from baselines import run

    db = tmp_path / "newer.sqlite"
    runs_table(db, columns=[*RUNS.columns, ("extra", "INTEGER NOT NULL")])
    args = ["--preset", "tiny", "--out", str(tmp_path), "--db", str(db)]
    with pytest.raises(SystemExit) as stopped:
        run.main([*args, "--workers", "0", "--no-report"])
    text = str(stopped.value.code)
    assert text.startswith(f"error: {db} is not a results database of this version")
    assert "column extra INTEGER NOT NULL" in text


def test_an_insert_passes_over_its_own_key_only(tmp_path):
    db = tmp_path / "loud.sqlite"
    con = results.connect(db, [SMALL])
    row = {"preset": "a", "name": "x", "value": 1.0}
    assert SMALL.insert(con, row)
    assert not SMALL.insert(con, {**row, "value": 2.0})  # a true duplicate
    con.close()
    # A table the schema check never saw: a NOT NULL column SMALL lacks.
    other = tmp_path / "newer.sqlite"
    con = sqlite3.connect(other, isolation_level=None)
    con.execute(
        "CREATE TABLE things (preset TEXT, name TEXT, value REAL, "
        "extra INTEGER NOT NULL, UNIQUE (preset, name))"
    )
    with pytest.raises(sqlite3.IntegrityError, match=r"NOT NULL .*things\.extra"):
        SMALL.insert(con, row)
    assert not con.in_transaction
    assert con.execute("SELECT COUNT(*) FROM things").fetchone()[0] == 0
    con.close()
