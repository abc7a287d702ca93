"""The results database: tables, valid rows, transactions, read-only reads.

A study's rows go to one SQLite database (:func:`connect`), one :class:`Table`
per kind of row, keyed by its ``UNIQUE`` columns. A row with a required column
NULL, of the wrong SQL type or failing the study's own checks is *invalid*
(:meth:`Table.problems`): the engine (:mod:`baselines.engine.grid`) redoes it, and the
reports leave it out (:func:`split_rows`, :func:`invalid_note`). Reports read a
stored database read-only (:func:`read_rows`); every row records the env's
code (:func:`env_version`).

A database carries its schema version (:data:`SCHEMA_VERSION`) in SQLite's
``user_version``. One of another version, or whose tables differ from this
version's in anything but columns it can add (a column's type or ``NOT NULL``,
a column of its own, another key), is refused with
:class:`SchemaMismatch`, which names the file and the differences. A write the
database refuses (its disk full, it read-only) raises
:class:`DatabaseWriteError`, naming the file, once the transaction is rolled
back: nothing of it is kept.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sqlite3
from collections.abc import Callable, Generator, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.engine import leases
from baselines.engine.columns import (
    EVALUATION_COLUMNS as EVALUATION_COLUMNS,
)
from baselines.engine.columns import (
    MEAN_COLUMNS as MEAN_COLUMNS,
)
from baselines.engine.columns import (
    OUTCOME_COUNT_COLUMNS as OUTCOME_COUNT_COLUMNS,
)
from baselines.engine.columns import (
    TRAINING_COLUMNS as TRAINING_COLUMNS,
)
from baselines.engine.columns import (
    env_version as env_version,
)
from baselines.engine.columns import (
    evaluation_cells as evaluation_cells,
)
from baselines.engine.errors import DatabaseWriteError as DatabaseWriteError
from baselines.engine.errors import GridWarning as GridWarning
from baselines.engine.errors import NotAResultsDatabase as NotAResultsDatabase
from baselines.engine.errors import SchemaMismatch as SchemaMismatch
from baselines.engine.schema import (
    SCHEMA_VERSION,
    check_schema,
    schema_changes,
    table_changes,
    table_differences,
)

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
        for sql in self.changes(con):
            con.execute(sql)
        con.commit()

    def changes(self, con: sqlite3.Connection) -> list[str]:
        """The statements that create the table, or add the columns it lacks."""
        cols = ", ".join(f"{n} {t}" for n, t in self.columns)
        create = (
            f"CREATE TABLE IF NOT EXISTS {self.name} "
            f"({cols}, UNIQUE ({', '.join(self.key)}))"
        )
        return table_changes(con, self.name, self.columns, create)

    def differences(self, con: sqlite3.Connection) -> list[str]:
        """How the table in ``con`` differs from this one (nothing: it does not).

        Columns it lacks are no difference (:meth:`changes` adds them).
        """
        return table_differences(con, self.name, self.columns, self.key)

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
        # Only a row of the same key is passed over: any other constraint a
        # row breaks raises (INSERT OR IGNORE would count it a duplicate).
        sql = (
            f"INSERT INTO {self.name} ({', '.join(names)}) "
            f"VALUES ({', '.join('?' for _ in names)}) "
            f"ON CONFLICT ({', '.join(self.key)}) DO NOTHING"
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

    Raises:
        DatabaseWriteError: The database refused a write of the transaction
            (its disk is full, it is read-only); the transaction is rolled back.
    """
    try:
        con.execute("BEGIN IMMEDIATE")
        try:
            yield
            con.execute("COMMIT")
        except BaseException:
            # SQLite rolls some failed transactions back itself (a full disk):
            # a second ROLLBACK would fail and hide why.
            if con.in_transaction:
                con.execute("ROLLBACK")
            raise
    except sqlite3.OperationalError as err:
        refused = _write_error(_db_file(con), err)
        if refused is None:
            raise
        raise refused from err


def _db_file(con: sqlite3.Connection) -> str:
    """The file of ``con``'s main database."""
    return next(r[2] for r in con.execute("PRAGMA database_list") if r[1] == "main")


def _write_error(db: str | Path, err: sqlite3.Error) -> DatabaseWriteError | None:
    """``err`` told as a :class:`DatabaseWriteError` if the disk refused a write."""
    # The primary result code: extended codes (SQLITE_READONLY_DBMOVED...) add
    # bits above the low byte.
    code = (getattr(err, "sqlite_errorcode", None) or 0) & 0xFF
    if code == sqlite3.SQLITE_FULL:
        why = f"disk full ({err})"
    elif code == sqlite3.SQLITE_READONLY:
        why = f"read-only, a read-only mount or a file this user may not write ({err})"
    else:
        return None
    return DatabaseWriteError(
        f"cannot write the results database {db}: {why}; the transaction was "
        "rolled back, nothing of it is kept"
    )


def _not_ours(db: str | Path, err: BaseException | str) -> NotAResultsDatabase:
    return NotAResultsDatabase(f"{db} is not a segswarm results database ({err})")


def connect(db: str | Path, tables: Sequence[Table]) -> sqlite3.Connection:
    """Open (creating if needed) a results database with ``tables`` in it.

    The tables and the leases are created, columns an older database lacks
    added, and the schema version stamped, in one transaction. A database
    that needs only its stamp and takes no write (read-only) is opened
    without it: it fails at its first write, if any.

    The connection commits each statement unless a :func:`transaction` is open.

    Raises:
        NotAResultsDatabase: The file is not SQLite, or holds tables but none
            of ours.
        SchemaMismatch: The database is of another schema version, or one of
            its tables differs from ours.
        DatabaseWriteError: The file cannot be created (a read-only folder,
            a full disk), or the tables or columns it lacks cannot be written.
    """
    try:
        Path(db).parent.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(str(db), timeout=60.0, isolation_level=None)
    except (OSError, sqlite3.OperationalError) as err:
        why = err.strerror if isinstance(err, OSError) else str(err)
        folder = Path(db).parent
        # SQLite's words ("unable to open database file") do not say why.
        if folder.is_dir() and not os.access(folder, os.W_OK):
            why = f"read-only, its folder {folder} takes no new file ({why})"
        raise DatabaseWriteError(
            f"cannot create the results database {db}: {why}"
        ) from err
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
    try:
        version = check_schema(db, con, tables)
        if version != SCHEMA_VERSION or schema_changes(con, tables):
            try:
                with transaction(con):  # changes seen again under the write lock
                    for sql in schema_changes(con, tables):
                        con.execute(sql)
                    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            except DatabaseWriteError:
                if schema_changes(con, tables):
                    raise
    except BaseException:
        con.close()
        raise
    return con


def read_rows(
    db: str | Path, table: Table, preset: str | None = None
) -> list[dict[str, Any]]:
    """Every row of ``table`` (of ``preset``, if given) as a dict, valid or not.

    The database is opened read-only: reading a stored database for a report
    never changes it (nor stamps its version). A missing file or table has no
    rows. Columns an older database lacks read as their :attr:`Table.defaults`
    (:meth:`Table.fill`).

    Raises:
        NotAResultsDatabase: The file is not SQLite.
        SchemaMismatch: The database is of another schema version, or
            ``table`` in it differs from ours.
    """
    if not Path(db).exists():
        return []
    con = sqlite3.connect(Path(db).resolve().as_uri() + "?mode=ro", uri=True)
    con.row_factory = sqlite3.Row
    try:
        check_schema(db, con, [table])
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
