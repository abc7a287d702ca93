"""The results database's schema: its version, and how a table differs from ours.

A database carries its schema version (:data:`SCHEMA_VERSION`) in SQLite's
``user_version``. :func:`check_schema` refuses one of another version, or whose
tables differ from this version's in anything but columns it can add (a
column's type or ``NOT NULL``, a column of its own, another key), naming the
file and the differences; :func:`schema_changes` lists the statements that
bring a matching database up to date (new tables, added nullable columns).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from baselines.engine import leases
from baselines.engine.errors import SchemaMismatch

if TYPE_CHECKING:
    from baselines.engine.results import Table


#: The schema this version writes, stamped in each database's ``user_version``.
#: A database without a stamp (0) is of version 1 if its tables match.
SCHEMA_VERSION = 1


def declared(kind: str) -> tuple[str, bool]:
    """``(SQL type, NOT NULL)`` of a column declaration (``TEXT NOT NULL``)."""
    return kind.split()[0].upper(), "NOT NULL" in " ".join(kind.upper().split())


def table_changes(
    con: sqlite3.Connection,
    name: str,
    columns: Sequence[tuple[str, str]],
    create: str,
) -> list[str]:
    """``[create]`` if table ``name`` is not there, else its missing columns' ALTERs."""
    have = {r[1] for r in con.execute(f"PRAGMA table_info({name})")}
    if not have:
        return [create]
    return [
        f"ALTER TABLE {name} ADD COLUMN {n} {kind}"
        for n, kind in columns
        if n not in have
    ]


def table_differences(
    con: sqlite3.Connection,
    name: str,
    columns: Sequence[tuple[str, str]],
    key: Sequence[str],
) -> list[str]:
    """How table ``name`` in ``con`` differs from ``columns`` keyed by ``key``.

    Compared: each column's SQL type and ``NOT NULL``, columns of its own, and
    its unique keys. Defaults are not: every insert sets every column. A
    missing column is a difference only where it cannot be added to the rows
    there (``NOT NULL``); nothing differs in a table that is not there.
    """
    info = list(con.execute(f"PRAGMA table_info({name})"))
    if not info:
        return []
    have = {r[1]: (r[2].upper(), bool(r[3])) for r in info}
    want = {n: declared(kind) for n, kind in columns}
    out = []
    for col, (kind, not_null) in have.items():
        shown = f"{kind} NOT NULL" if not_null else kind
        if col not in want:
            out.append(f"column {col} {shown} is not this version's")
        elif (kind, not_null) != want[col]:
            wanted = f"{want[col][0]} NOT NULL" if want[col][1] else want[col][0]
            out.append(f"{col} is {shown} (this version: {wanted})")
    out += [
        f"column {col} is missing and, NOT NULL, cannot be added"
        for col, (_, not_null) in want.items()
        if col not in have and not_null and col not in key
    ]
    keys = []
    for index in con.execute(f"PRAGMA index_list({name})"):
        if index[2]:  # unique
            cols = con.execute(f'PRAGMA index_info("{index[1]}")')
            keys.append(tuple(r[2] for r in cols))
    if sorted(map(sorted, keys)) != [sorted(key)]:
        shown = " and ".join(f"({', '.join(k)})" for k in keys) or "none"
        out.append(f"its key is {shown} (this version: ({', '.join(key)}))")
    return out


def check_schema(
    db: str | Path, con: sqlite3.Connection, tables: Sequence[Table]
) -> int:
    """``con``'s schema version, checked with its ``tables`` and the leases.

    Raises:
        SchemaMismatch: Another version, or a table that differs.
    """
    version = con.execute("PRAGMA user_version").fetchone()[0]
    if version not in (0, SCHEMA_VERSION):
        newer = " (a newer segswarm wrote it?)" if version > SCHEMA_VERSION else ""
        raise SchemaMismatch(
            f"{db} is a results database of schema version {version}{newer}; this "
            f"segswarm reads and writes version {SCHEMA_VERSION}: use another --db"
        )
    found = [(t.name, t.differences(con)) for t in tables]
    found.append(
        (leases.TABLE, table_differences(con, leases.TABLE, leases.COLUMNS, leases.KEY))
    )
    bad = [f"table {name}: {'; '.join(diffs)}" for name, diffs in found if diffs]
    if bad:
        raise SchemaMismatch(
            f"{db} is not a results database of this version (schema version "
            f"{SCHEMA_VERSION}): {' / '.join(bad)}; this version neither writes "
            "nor reads it: use another --db"
        )
    return int(version)


def schema_changes(con: sqlite3.Connection, tables: Sequence[Table]) -> list[str]:
    """What a database of this version lacks: tables, columns, the leases table."""
    out = [sql for table in tables for sql in table.changes(con)]
    return out + table_changes(con, leases.TABLE, leases.COLUMNS, leases.SCHEMA)
