"""What the engine raises and warns: a file it will not use, a write refused.

Re-exported by :mod:`baselines.engine.results`, where they were first defined.
"""

from __future__ import annotations


class GridWarning(UserWarning):
    """Something the engine redoes rather than trusts (a row, a checkpoint)."""


class NotAResultsDatabase(ValueError):
    """A ``--db`` that is not SQLite, or a SQLite file of something else."""


class SchemaMismatch(NotAResultsDatabase):
    """A results database of another schema version, or with other tables.

    The message names the file and, table by table, the columns and keys that
    differ from what this version writes.
    """


class DatabaseWriteError(RuntimeError):
    """A write the results database refused: its disk is full, or it is read-only.

    Raised once the transaction is rolled back: nothing of it was kept. The
    message names the file and the cause.
    """
