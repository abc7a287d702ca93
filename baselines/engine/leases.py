"""Task leases: runners sharing one results database do no task twice.

Before a runner runs a task it claims it in the database's ``leases`` table -
the task's key, the owner (host, process id, process start time, a per-run
nonce) and an expiry - in a ``BEGIN IMMEDIATE`` transaction, so two runners
never claim the same task. A :class:`Heartbeat` thread renews the owner's
leases while it runs; the task's rows and the release of its lease are
committed together.

A lease stops counting when it expires (its owner stopped renewing it: the
owner is dead, or cut off from the database) or, on the owner's own host, as
soon as the owner's process is gone - a runner restarted after ``kill -9``
takes its dead predecessor's tasks over at once, without waiting for expiry.
"""

from __future__ import annotations

import os
import secrets
import socket
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from segswarm.files import pid_alive

TABLE = "leases"
SECONDS = 120.0  # default time-to-live; renewed every quarter of it

COLUMNS = (
    ("task", "TEXT PRIMARY KEY"),
    ("owner", "TEXT NOT NULL"),
    ("host", "TEXT NOT NULL"),
    ("pid", "INTEGER NOT NULL"),
    ("pid_start", "INTEGER"),
    ("claimed", "REAL NOT NULL"),
    ("expires", "REAL NOT NULL"),
)
KEY = ("task",)
SCHEMA = (
    f"CREATE TABLE IF NOT EXISTS {TABLE} "
    f"({', '.join(f'{name} {kind}' for name, kind in COLUMNS)})"
)


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux).

    With the pid it names one process: a pid reused by a later process has
    another start time. ``None`` where ``/proc`` is not there.
    """
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[-1].split()[19])


@dataclass(frozen=True)
class Owner:
    """Who holds a lease: a host, a process on it, and one run of that process.

    Attributes:
        host: Host name.
        pid: Process id of the runner (the driver, not its workers).
        pid_start: :func:`process_start` of that process.
        nonce: Distinguishes runs of one process (in tests, one after another).
    """

    host: str
    pid: int
    pid_start: int | None
    nonce: str

    @classmethod
    def me(cls) -> Owner:
        """This process, for one run."""
        pid = os.getpid()
        return cls(socket.gethostname(), pid, process_start(pid), secrets.token_hex(4))

    @property
    def ident(self) -> str:
        """``host:pid:start:nonce``: the ``owner`` column."""
        return f"{self.host}:{self.pid}:{self.pid_start}:{self.nonce}"


@dataclass(frozen=True)
class Lease:
    """One row of the table."""

    task: str
    owner: str
    host: str
    pid: int
    pid_start: int | None
    expires: float

    def live(self, now: float) -> bool:
        """Whether it still holds: not expired, and its owner runs if it is ours."""
        if self.expires <= now:
            return False
        if self.host != socket.gethostname():
            return True  # another host's process: only its expiry can tell
        if not pid_alive(self.pid):
            return False
        start = process_start(self.pid)
        return start is None or self.pid_start is None or start == self.pid_start


def create(con: sqlite3.Connection) -> None:
    """Create the table if the database has none."""
    con.execute(SCHEMA)


def read(con: sqlite3.Connection, prefix: str) -> dict[str, Lease]:
    """The leases whose task key starts with ``prefix``, by task key."""
    cur = con.execute(
        f"SELECT task, owner, host, pid, pid_start, expires FROM {TABLE} "
        "WHERE substr(task, 1, ?) = ?",
        (len(prefix), prefix),
    )
    return {r[0]: Lease(*r) for r in cur}


def claim(con: sqlite3.Connection, task: str, owner: Owner, ttl: float) -> None:
    """Write ``owner``'s lease on ``task`` (inside the caller's transaction)."""
    now = time.time()
    con.execute(
        f"INSERT OR REPLACE INTO {TABLE} "
        "(task, owner, host, pid, pid_start, claimed, expires) "
        "VALUES (?, ?, ?, ?, ?, ?, ?)",
        (task, owner.ident, owner.host, owner.pid, owner.pid_start, now, now + ttl),
    )


def release(con: sqlite3.Connection, task: str, owner: Owner) -> bool:
    """Drop ``owner``'s lease on ``task``; False if it was not (or no longer) ours."""
    cur = con.execute(
        f"DELETE FROM {TABLE} WHERE task = ? AND owner = ?", (task, owner.ident)
    )
    return cur.rowcount == 1


def count(con: sqlite3.Connection, owner: Owner) -> int:
    """How many leases ``owner`` holds."""
    cur = con.execute(f"SELECT COUNT(*) FROM {TABLE} WHERE owner = ?", (owner.ident,))
    return int(cur.fetchone()[0])


def release_all(con: sqlite3.Connection, owner: Owner) -> int:
    """Drop every lease of ``owner``; how many there were."""
    cur = con.execute(f"DELETE FROM {TABLE} WHERE owner = ?", (owner.ident,))
    return cur.rowcount


class Heartbeat:
    """A daemon thread that renews an owner's leases every ``ttl / 4`` seconds.

    It has its own connection (sqlite connections stay in their thread). A
    renewal that finds the database locked tries again at the next beat.
    """

    def __init__(self, db: str | Path, owner: Owner, ttl: float) -> None:
        self.db = str(db)
        self.owner = owner
        self.ttl = ttl
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._beat, name="segswarm-lease-heartbeat", daemon=True
        )

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _beat(self) -> None:
        con = sqlite3.connect(self.db, timeout=self.ttl / 8, isolation_level=None)
        try:
            while not self._stop.wait(self.ttl / 4):
                try:
                    con.execute(
                        f"UPDATE {TABLE} SET expires = ? WHERE owner = ?",
                        (time.time() + self.ttl, self.owner.ident),
                    )
                except sqlite3.OperationalError:  # locked: the next beat retries
                    continue
        finally:
            con.close()
