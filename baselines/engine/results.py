"""The results database: tables, valid rows, transactions, read-only reads.

A study's rows go to one SQLite database (:func:`connect`), one :class:`Table`
per kind of row, keyed by its ``UNIQUE`` columns. A row with a required column
NULL, of the wrong SQL type or failing the study's own checks is *invalid*
(:meth:`Table.problems`): the engine (:mod:`baselines.engine.grid`) redoes it, and the
reports leave it out (:func:`split_rows`, :func:`invalid_note`). Reports read a
stored database read-only (:func:`read_rows`); every row records the env's
code (:func:`env_version`).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import hashlib
import json
import sqlite3
import time
from collections.abc import Callable, Generator, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.engine import leases
from baselines.scoring.outcomes import OUTCOME_COLUMNS, outcome_column_type


class GridWarning(UserWarning):
    """Something the engine redoes rather than trusts (a row, a checkpoint)."""


class NotAResultsDatabase(ValueError):
    """A ``--db`` that is not SQLite, or a SQLite file of something else."""


# -- the results table ---------------------------------------------------------


@dataclass(frozen=True)
class Table:
    """A results table: its columns (name, SQL type), in order, and its key.

    Attributes:
        name: SQL table name.
        columns: ``(name, type)`` of every column, in table order.
        key: The columns of the ``UNIQUE`` constraint; ``preset`` among them.
        required: Columns besides the key that a valid row has (not NULL).
        check: ``check(row) -> [problem]``: the study's consistency rules of a
            row whose required columns are there and of their SQL types.
        defaults: Columns added after databases were written without them, and
            the value an older row reads as where the column is absent or NULL
            (:meth:`fill`): such a row stays valid and is not redone.
    """

    name: str
    columns: tuple[tuple[str, str], ...]
    key: tuple[str, ...]
    required: tuple[str, ...] = ()
    check: Callable[[Mapping[str, Any]], list[str]] | None = None
    defaults: Mapping[str, Any] = field(default_factory=dict, hash=False)

    def fill(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """``row`` with each :attr:`defaults` column that is absent or NULL set."""
        out = dict(row)
        for name, value in self.defaults.items():
            if out.get(name) is None:
                out[name] = value
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in table order."""
        return tuple(n for n, _ in self.columns)

    def create(self, con: sqlite3.Connection) -> None:
        """Create the table if needed; add columns an older database lacks."""
        cols = ", ".join(f"{n} {t}" for n, t in self.columns)
        con.execute(
            f"CREATE TABLE IF NOT EXISTS {self.name} "
            f"({cols}, UNIQUE ({', '.join(self.key)}))"
        )
        have = {r[1] for r in con.execute(f"PRAGMA table_info({self.name})")}
        for name, kind in self.columns:
            if name not in have:
                con.execute(f"ALTER TABLE {self.name} ADD COLUMN {name} {kind}")
        con.commit()

    def key_of(self, row: Mapping[str, Any]) -> tuple[Any, ...]:
        """The row's key values."""
        return tuple(row.get(k) for k in self.key)

    def problems(self, row: Mapping[str, Any]) -> list[str]:
        """Why ``row`` is not a valid result (nothing: it is)."""
        row = self.fill(row)
        missing = [
            n for n in dict.fromkeys((*self.key, *self.required)) if row.get(n) is None
        ]
        if missing:
            return [f"{', '.join(missing)} NULL"]
        out = []
        for name, kind in self.columns:
            value = row.get(name)
            if value is None:
                continue
            sql = kind.split()[0].upper()
            if sql == "INTEGER" and (type(value) is not int):
                out.append(f"{name} is not an integer: {value!r}")
            elif sql == "REAL" and not (
                isinstance(value, (int, float)) and not isinstance(value, bool)
            ):
                out.append(f"{name} is not a number: {value!r}")
            elif sql == "TEXT" and not isinstance(value, str):
                out.append(f"{name} is not text: {value!r}")
        if out or self.check is None:
            return out
        return self.check(row)

    def scan(
        self, con: sqlite3.Connection, preset: str
    ) -> list[tuple[int, tuple[Any, ...], list[str]]]:
        """``(rowid, key, problems)`` of every invalid row of ``preset``."""
        cur = con.execute(
            f"SELECT rowid, * FROM {self.name} WHERE preset = ?", (preset,)
        )
        names = [d[0] for d in cur.description][1:]
        bad = []
        for rowid, *values in cur:
            row = dict(zip(names, values, strict=True))
            problems = self.problems(row)
            if problems:
                bad.append((rowid, self.key_of(row), problems))
        return bad

    def done_keys(
        self,
        con: sqlite3.Connection,
        preset: str,
        invalid: Iterable[int] = (),
    ) -> set[tuple[Any, ...]]:
        """Keys of the rows of ``preset``, leaving out the ``invalid`` rowids."""
        skip = set(invalid)
        cur = con.execute(
            f"SELECT rowid, {', '.join(self.key)} FROM {self.name} WHERE preset = ?",
            (preset,),
        )
        return {tuple(r[1:]) for r in cur if r[0] not in skip}

    def insert(self, con: sqlite3.Connection, row: Mapping[str, Any]) -> bool:
        """Insert one row in its own transaction; False if its key was there."""
        with transaction(con):
            return self.insert_over(con, row, frozenset())

    def insert_over(
        self, con: sqlite3.Connection, row: Mapping[str, Any], replace: frozenset[int]
    ) -> bool:
        """Insert ``row`` (in the caller's transaction) over an invalid row of its key.

        ``replace``: rowids of invalid rows; a row of the same key that is one
        of them is replaced, any other stays and ``row`` is dropped.
        """
        names = self.names
        sql = (
            f"INSERT OR IGNORE INTO {self.name} ({', '.join(names)}) "
            f"VALUES ({', '.join('?' for _ in names)})"
        )
        values = [row.get(n) for n in names]
        if con.execute(sql, values).rowcount == 1:
            return True
        if not replace:
            return False
        where = " AND ".join(f"{k} = ?" for k in self.key)
        old = con.execute(
            f"SELECT rowid FROM {self.name} WHERE {where}", self.key_of(row)
        ).fetchone()
        if old is None or old[0] not in replace:
            return False
        con.execute(f"DELETE FROM {self.name} WHERE rowid = ?", (old[0],))
        return con.execute(sql, values).rowcount == 1


def split_rows(
    table: Table, rows: Iterable[dict[str, Any]]
) -> tuple[list[dict[str, Any]], list[tuple[tuple[Any, ...], list[str]]]]:
    """``(valid rows, [(key, problems)] of the others)``: for the reports."""
    good, bad = [], []
    for row in rows:
        problems = table.problems(row)
        if problems:
            bad.append((table.key_of(row), problems))
        else:
            good.append(row)
    return good, bad


def invalid_note(table: Table, bad: Sequence[tuple[tuple[Any, ...], list[str]]]) -> str:
    """A report's paragraph on the rows it left out (empty if none)."""
    if not bad:
        return ""
    lines = [
        f"Warning: {len(bad)} invalid row(s) of {table.name} left out of these "
        "tables (a rerun of the preset redoes them):"
    ]
    lines += [f"- {key}: {'; '.join(problems)}" for key, problems in bad[:20]]
    if len(bad) > 20:
        lines.append(f"- ... and {len(bad) - 20} more")
    return "\n".join(lines) + "\n"


def report_rows(
    db: str | Path, table: Table, preset: str | None = None
) -> tuple[list[dict[str, Any]], str]:
    """A report's rows: the valid rows of ``table`` (of ``preset``) and a note.

    The note is :func:`invalid_note` on the rows left out (empty if none).
    """
    rows, bad = split_rows(table, read_rows(db, table, preset))
    return rows, invalid_note(table, bad)


def no_rows_text(what: str, note: str) -> str:
    """What a report returns with no valid row: ``no {what} in the database``.

    ``note`` (from :func:`report_rows`) follows when rows were left out.
    """
    if note:
        return f"no valid {what} in the database\n{note}"
    return f"no {what} in the database"


def report_main(
    report: Callable[[str, str, str | None], str],
    description: str,
    out_help: str,
    argv: Sequence[str] | None,
) -> int:
    """A report's command line (``--db``, ``--out``, ``--preset``): print it."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--db", required=True, help="SQLite results database")
    parser.add_argument("--out", required=True, help=out_help)
    parser.add_argument("--preset", default=None, help="only this preset's rows")
    args = parser.parse_args(argv)
    print(report(args.db, args.out, args.preset))
    return 0


@contextlib.contextmanager
def transaction(con: sqlite3.Connection) -> Generator[None, None, None]:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (rolled back on an exception).

    IMMEDIATE takes the write lock at the start: two runners' transactions on
    one database run one after the other, so what one reads still holds when
    it writes.
    """
    con.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        con.execute("ROLLBACK")
        raise
    con.execute("COMMIT")


def _not_ours(db: str | Path, err: BaseException | str) -> NotAResultsDatabase:
    return NotAResultsDatabase(f"{db} is not a segswarm results database ({err})")


def connect(db: str | Path, tables: Sequence[Table]) -> sqlite3.Connection:
    """Open (creating if needed) a results database with ``tables`` in it.

    The connection commits each statement unless a :func:`transaction` is open.

    Raises:
        NotAResultsDatabase: The file is not SQLite, or holds tables but none
            of ours.
    """
    Path(db).parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(str(db), timeout=60.0, isolation_level=None)
    try:
        have = {
            r[0]
            for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")
            if not r[0].startswith("sqlite_")
        }
    except sqlite3.OperationalError:
        con.close()
        raise
    except sqlite3.DatabaseError as err:  # "file is not a database", corrupt
        con.close()
        raise _not_ours(db, err) from None
    ours = {t.name for t in tables} | {leases.TABLE}
    if have and not have & ours:
        con.close()
        raise _not_ours(
            db, f"its tables {sorted(have)} are none of {sorted(ours - {leases.TABLE})}"
        )
    for table in tables:
        table.create(con)
    return con


def read_rows(
    db: str | Path, table: Table, preset: str | None = None
) -> list[dict[str, Any]]:
    """Every row of ``table`` (of ``preset``, if given) as a dict, valid or not.

    The database is opened read-only: reading a stored database for a report
    never changes it. A missing file or table has no rows. Columns an older
    database lacks read as their :attr:`Table.defaults` (:meth:`Table.fill`).

    Raises:
        NotAResultsDatabase: The file is not SQLite.
    """
    if not Path(db).exists():
        return []
    con = sqlite3.connect(Path(db).resolve().as_uri() + "?mode=ro", uri=True)
    con.row_factory = sqlite3.Row
    try:
        sql = f"SELECT * FROM {table.name}" + (" WHERE preset = ?" if preset else "")
        cur = con.execute(sql, (preset,) if preset else ())
        return [table.fill(dict(r)) for r in cur]
    except sqlite3.OperationalError as err:
        if "no such table" in str(err):
            return []
        raise
    except sqlite3.DatabaseError as err:
        raise _not_ours(db, err) from None
    finally:
        con.close()


# -- columns the studies' tables share -------------------------------------------

#: One count per way an episode ends (an outcome added later defaults to 0).
OUTCOME_COUNT_COLUMNS = tuple(
    (name, outcome_column_type(name)) for name in OUTCOME_COLUMNS
)
#: The means over the row's episodes.
MEAN_COLUMNS = (
    ("mean_steps", "REAL"),
    ("mean_return", "REAL"),
    ("mean_segregated", "REAL"),
)
#: What training the row's learner took (NULL for a policy that does not learn).
TRAINING_COLUMNS = (
    ("train_frames", "INTEGER"),
    ("train_seconds", "REAL"),
    ("train_fps", "REAL"),
)
#: How the row was evaluated and recorded (:func:`evaluation_cells`).
EVALUATION_COLUMNS = (
    ("eval_seconds", "REAL"),
    ("eval_seed", "INTEGER"),
    ("outcomes", "TEXT"),  # JSON: the outcome codes (each study says of what)
    ("created", "REAL"),
    ("env_version", "TEXT"),  # segswarm version + hash of its sources
)


def evaluation_cells(
    t0: float, seed: int, outcomes: Any, version: str
) -> dict[str, Any]:
    """A row's :data:`EVALUATION_COLUMNS`: the test started at ``t0`` (perf counter).

    ``outcomes`` is stored as JSON; ``version`` is :func:`env_version`.
    """
    return {
        "eval_seconds": time.perf_counter() - t0,
        "eval_seed": seed,
        "outcomes": json.dumps(outcomes),
        "created": time.time(),
        "env_version": version,
    }


@functools.cache
def env_version() -> str:
    """The segswarm version and a hash of its sources, once per process.

    The env and its scripted swarm may change between runs of a long grid; the
    hash in every row shows which rows were computed with the same code (a
    process keeps the modules it imported first, so it hashes once).
    """
    import segswarm

    root = Path(segswarm.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return f"{segswarm.__version__}+{digest.hexdigest()[:12]}"
