"""The experiment engine: a results table, resume, plan, seeds, executors, progress.

An experiment is a *study* - a results table, a ``plan`` that lists the tasks
whose rows are missing, and a task function - run on one of its presets by
:func:`run`. The single-learner study (:mod:`baselines.paper_study`) and the
multi-agent study (:mod:`baselines.marl_study`) are two such studies; the
command line over both is :mod:`baselines.experiment`.

What the engine guarantees, whatever the study:

* **Every row once.** A row is keyed by its table's ``UNIQUE`` columns (the
  preset among them); a task's rows are inserted together, in one transaction.
  A restarted run asks the study to plan only the rows not there yet, so a
  killed run resumes without losing or duplicating results.
* **Only valid rows count.** A row with a required column NULL, counts that do
  not add up or a malformed outcome list (a hand edit, a foreign writer) is not
  done: it is redone, and replaced, with a warning naming its key.
* **No task twice, even with several runners on one database.** A runner
  leases a task in the database before running it (:mod:`baselines.leases`)
  and skips, then waits for, tasks leased by a live runner.
* **Learners are not retrained, nor reused when they do not match.** A task
  that trains saves its learner under its ``checkpoint`` path before testing
  it, with a record of what it was trained for (preset, policy, training
  setup, repetition, seed, a hash of the training config). A later run reuses
  it only if that record matches its task; anything else - another preset's
  learner, a changed config, a foreign, truncated or corrupt file - is
  retrained with a warning, or, with ``on_mismatch="refuse"``, an error naming
  the file and the fields.
* **Workers die with their driver.** Pool workers get a parent-death signal and
  watch their parent; one whose driver is gone writes no checkpoint (rows are
  written by the driver only). Temporary files of writes killed midway are
  removed when the next run starts.
* **Common random numbers.** The first episode seed of a test depends only on
  the preset's seed, the repetition and the test (:func:`eval_seed`), so every
  policy of a repetition faces the same episodes.
* **Executors**: in this process, a local process pool, or a Ray cluster; all
  three give the same rows.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import sqlite3
import sys
import time
import warnings
from collections.abc import Callable, Generator, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from baselines import leases
from baselines.common import derive_seed
from baselines.executors import (
    Executor,
    InlineExecutor,
    PoolExecutor,
    RayExecutor,
    refuse_if_orphaned,
)
from segswarm._io import clean_stale_temps

DB_NAME = "segswarm.sqlite"  # the default database, in the output folder
ON_MISMATCH = ("retrain", "refuse")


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
    """

    name: str
    columns: tuple[tuple[str, str], ...]
    key: tuple[str, ...]
    required: tuple[str, ...] = ()
    check: Callable[[Mapping[str, Any]], list[str]] | None = None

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
    never changes it. A missing file or table has no rows.

    Raises:
        NotAResultsDatabase: The file is not SQLite.
    """
    if not Path(db).exists():
        return []
    con = sqlite3.connect(Path(db).resolve().as_uri() + "?mode=ro", uri=True)
    con.row_factory = sqlite3.Row
    try:
        sql = f"SELECT * FROM {table.name}" + (" WHERE preset = ?" if preset else "")
        return [dict(r) for r in con.execute(sql, (preset,) if preset else ())]
    except sqlite3.OperationalError as err:
        if "no such table" in str(err):
            return []
        raise
    except sqlite3.DatabaseError as err:
        raise _not_ours(db, err) from None
    finally:
        con.close()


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


# -- tasks ---------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    """One unit of work: train (or load) a policy and run its tests.

    Attributes:
        preset: Preset name.
        policy: What is tested (a learner's algorithm or a heuristic).
        train: What it trains on (the study's name for it; ``"-"``: nothing).
        repetition: Repetition index.
        tests: (test, condition) pairs still missing from the table.
        episodes: Episodes per test.
        seed: Training / policy seed.
        overrides: Config overrides of the trained algorithm.
        checkpoint: Where the learner is saved (and loaded from if it exists);
            ``None`` on workers that do not share the driver's disk.
        preloaded: The saved learner itself, shipped to such workers.
        seeds: First episode seed of each test, filled in by :func:`run`.
        on_mismatch: A saved learner that does not match: ``"retrain"`` it or
            ``"refuse"`` (raise); set by :func:`run`.
    """

    preset: str
    policy: str
    train: str
    repetition: int
    tests: tuple[tuple[str, str], ...]
    episodes: int
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)
    checkpoint: str | None = None
    preloaded: dict[str, Any] | None = None
    seeds: tuple[int, ...] = ()
    on_mismatch: str = "retrain"

    @property
    def ident(self) -> tuple[str, str, int]:
        """(policy, train, repetition): unique within a plan."""
        return (self.policy, self.train, self.repetition)


@dataclass
class Result:
    """What a task sends back: its rows and, if the driver must save it, a learner."""

    task: Task
    rows: list[dict[str, Any]]
    checkpoint: dict[str, Any] | None = None


class Preset(Protocol):
    """What the engine reads of a study's preset."""

    @property
    def name(self) -> str:
        """The preset's name (in every row's key)."""
        ...

    @property
    def seed(self) -> int:
        """Base seed of the whole grid."""
        ...


@dataclass(frozen=True)
class Study:
    """An experiment the engine can run on any of its presets.

    Attributes:
        name: Short name, for messages.
        table: The table its rows go to.
        plan: ``plan(preset, done_keys, out) -> [Task]``: the tasks whose rows
            are not all in ``done_keys``, in the order to run them.
        run_task: ``run_task(task) -> Result``; a module-level function (it is
            pickled to pool and Ray workers).
        seed_tag: Salt of the study's evaluation seeds.
        also_creates: Other tables its databases carry.
    """

    name: str
    table: Table
    plan: Callable[[Any, set[tuple[Any, ...]], Path], list[Task]]
    run_task: Callable[[Task], Result]
    seed_tag: str
    also_creates: tuple[Table, ...] = ()

    @property
    def tables(self) -> tuple[Table, ...]:
        """Every table the study's databases carry."""
        return (*self.also_creates, self.table)


def eval_seed(tag: str, seed: int, repetition: int, test: str, condition: str) -> int:
    """The first episode seed of a test: shared by every policy (common numbers)."""
    return derive_seed(tag, seed, repetition, test, condition) % 1_000_000_000


# -- learners: what a checkpoint must match to be reused -----------------------


def config_hash(config: Mapping[str, Any]) -> str:
    """A short hash of a JSON-able training config (key order does not matter)."""
    text = json.dumps(config, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def provenance(task: Task, config: Mapping[str, Any]) -> dict[str, Any]:
    """What a learner of ``task`` trained with ``config`` records about itself."""
    return {
        "preset": task.preset,
        "policy": task.policy,
        "train": task.train,
        "repetition": task.repetition,
        "seed": task.seed,
        "config_hash": config_hash(config),
        # The config itself (JSON values), to name the fields that differ.
        "config": json.loads(json.dumps(config, sort_keys=True, default=repr)),
    }


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): value}


def mismatches(ckpt: Mapping[str, Any], want: Mapping[str, Any]) -> dict[str, Any]:
    """``field: (saved, wanted)`` where a checkpoint's record differs from ``want``."""
    saved = ckpt.get("provenance")
    if not isinstance(saved, Mapping):
        return {"provenance": ("none recorded", "this task's")}
    bad = {
        k: (saved.get(k), v)
        for k, v in want.items()
        if k != "config" and saved.get(k) != v
    }
    if "config_hash" in bad:
        old, new = _flat(saved.get("config", {})), _flat(want["config"])
        bad.update(
            (f"config.{k}", (old.get(k), new.get(k)))
            for k in sorted(old.keys() | new.keys())
            if old.get(k) != new.get(k)
        )
    return bad


def learner_checkpoint(
    task: Task, train: Callable[[], dict[str, Any]], config: Mapping[str, Any]
) -> tuple[dict[str, Any], bool]:
    """The task's learner: shipped with it, saved by an earlier run, or trained now.

    A saved learner is reused only if its record (:func:`provenance`) matches
    the task's preset, policy, training setup, repetition, seed and the hash of
    ``config`` - every setting that affects training. One that does not, or a
    file that cannot be read as a segswarm checkpoint, is retrained with a
    :class:`GridWarning` (``task.on_mismatch == "refuse"``: a ``ValueError``
    naming the file and the fields). A learner trained now is saved at
    ``task.checkpoint`` when the task has one (local workers share the
    driver's disk), unless the worker's driver has died meanwhile.

    Args:
        task: The task.
        train: Trains the learner; returns its checkpoint dict.
        config: The training config (JSON values): the algorithm's config
            fields and the env settings it trains on.

    Returns:
        ``(checkpoint, for_driver)``: ``for_driver`` is true when the learner
        was trained here and not saved (the driver saves it).
    """
    want = provenance(task, config)
    where = task.checkpoint or "shipped with the task"
    ckpt = task.preloaded
    if ckpt is None and task.checkpoint and Path(task.checkpoint).exists():
        from baselines.nets import load_checkpoint

        try:
            ckpt = load_checkpoint(task.checkpoint)
        except ValueError as err:
            if task.on_mismatch == "refuse":
                raise
            warnings.warn(f"{err}: retraining it", GridWarning, stacklevel=2)
    if ckpt is not None:
        bad = mismatches(ckpt, want)
        if not bad:
            return ckpt, False
        text = ", ".join(
            f"{k} (saved {a!r}, wanted {b!r})" for k, (a, b) in bad.items()
        )
        if task.on_mismatch == "refuse":
            raise ValueError(
                f"checkpoint {where} does not match its task: {text}; delete it, "
                "use another --out, or let the runner retrain it"
            )
        warnings.warn(
            f"checkpoint {where} does not match its task: {text}: retraining it",
            GridWarning,
            stacklevel=2,
        )
    ckpt = {**train(), "provenance": want}
    if task.checkpoint:
        from baselines.nets import save_checkpoint

        save_checkpoint(ckpt, task.checkpoint, before_rename=refuse_if_orphaned)
        return ckpt, False
    return ckpt, True


def _ship(task: Task) -> Task:
    """The task as a worker without our disk gets it: the saved learner inside."""
    if not task.checkpoint:
        return task
    preloaded = None
    if Path(task.checkpoint).exists():
        from baselines.nets import load_checkpoint

        try:
            preloaded = load_checkpoint(task.checkpoint)
        except ValueError as err:
            if task.on_mismatch == "refuse":
                raise
            warnings.warn(f"{err}: retraining it", GridWarning, stacklevel=2)
    return dataclasses.replace(task, preloaded=preloaded, checkpoint=None)


# -- claiming tasks ------------------------------------------------------------


@dataclass
class _Claims:
    """The run's side of the leases: which task to run next, and its commit."""

    con: sqlite3.Connection
    study: Study
    preset: Any
    out: Path
    owner: leases.Owner
    ttl: float
    invalid: dict[int, tuple[Any, ...]]  # rowid -> key of the invalid rows seen
    on_mismatch: str
    started: set[tuple[str, str, int]] = field(default_factory=set)
    taken_over: int = 0

    @property
    def prefix(self) -> str:
        return f"{self.study.table.name}|{self.preset.name}|"

    def lease_key(self, task: Task) -> str:
        return self.prefix + "|".join(map(str, task.ident))

    def plan(self) -> list[Task]:
        table = self.study.table
        done = table.done_keys(self.con, self.preset.name, self.invalid)
        # A row seen invalid may have been replaced since, here or by another
        # runner (and SQLite may give the new row the old one's rowid): look again.
        for rowid in list(self.invalid):
            cur = self.con.execute(
                f"SELECT * FROM {table.name} WHERE rowid = ?", (rowid,)
            )
            values = cur.fetchone()
            if values is None:
                continue
            row = dict(zip([d[0] for d in cur.description], values, strict=True))
            if not table.problems(row):
                done.add(table.key_of(row))
                del self.invalid[rowid]
        return self.study.plan(self.preset, done, self.out)

    def claim(self) -> tuple[Task | None, int]:
        """Lease the first planned task nobody runs; ``(task, tasks others hold)``.

        Planned and leased in one IMMEDIATE transaction: a task another runner
        finished (rows committed, lease released) is no longer planned, and one
        it runs is leased; either way it is not taken.
        """
        busy = 0
        with transaction(self.con):
            held = leases.read(self.con, self.prefix)
            now = time.time()
            for task in self.plan():
                if task.ident in self.started:
                    continue  # in flight here
                key = self.lease_key(task)
                lease = held.get(key)
                if lease is not None and lease.owner != self.owner.ident:
                    if lease.live(now):
                        busy += 1
                        continue
                    self.taken_over += 1
                leases.claim(self.con, key, self.owner, self.ttl)
                self.started.add(task.ident)
                seeds = tuple(
                    eval_seed(
                        self.study.seed_tag, self.preset.seed, task.repetition, *test
                    )
                    for test in task.tests
                )
                return (
                    dataclasses.replace(
                        task, seeds=seeds, on_mismatch=self.on_mismatch
                    ),
                    busy,
                )
        return None, busy

    def finish(self, task: Task, rows: Sequence[Mapping[str, Any]]) -> tuple[int, int]:
        """Insert a task's rows and release its lease, together; (inserted, skipped)."""
        table = self.study.table
        for row in rows:
            problems = table.problems(row)
            if problems:
                raise RuntimeError(
                    f"the {self.study.name} study made an invalid {table.name} row "
                    f"{table.key_of(row)}: {'; '.join(problems)}"
                )
        replace = frozenset(self.invalid)
        inserted = 0
        with transaction(self.con):
            for row in rows:
                inserted += table.insert_over(self.con, row, replace)
            leases.release(self.con, self.lease_key(task), self.owner)
        return inserted, len(rows) - inserted


def _warn_invalid(
    table: Table, bad: Sequence[tuple[int, tuple[Any, ...], list[str]]]
) -> None:
    for _, key, problems in bad:
        warnings.warn(
            f"row {key} of {table.name} is invalid ({'; '.join(problems)}): "
            "it is redone and replaced",
            GridWarning,
            stacklevel=3,
        )


# -- the run loop --------------------------------------------------------------


def run(
    study: Study,
    preset: Preset,
    out: str | Path,
    *,
    db: str | Path | None = None,
    workers: int = 1,
    ray_address: str | None = None,
    max_tasks: int | None = None,
    log: Any = None,
    on_mismatch: str = "retrain",
    lease_seconds: float = leases.SECONDS,
) -> dict[str, int]:
    """Run every missing task of ``preset``; write its rows and learners.

    Args:
        study: What to run.
        preset: Which of its grids.
        out: Output folder (checkpoints, default database, report).
        db: Database path (default ``out/segswarm.sqlite``).
        workers: Local processes; 0 runs tasks in this process.
        ray_address: Run on Ray at this address (``"auto"``, ``"local"``...).
        max_tasks: Stop after this many tasks (a deliberate partial run).
        log: Where progress lines go (default: ``sys.stderr`` at call time).
        on_mismatch: A saved learner that does not match its task (or cannot
            be read): ``"retrain"`` it, or ``"refuse"`` (raise ``ValueError``).
        lease_seconds: Lifetime of this runner's leases, renewed every quarter
            of it; another host takes a task over that long after a crash.

    Returns:
        ``{"tasks": ..., "inserted": ..., "skipped_duplicates": ...,
        "taken_over": ...}``: tasks run here, rows written, rows another
        writer had written first, leases of dead runners taken over.
    """
    if on_mismatch not in ON_MISMATCH:
        raise ValueError(f"on_mismatch must be one of {ON_MISMATCH}: {on_mismatch!r}")
    if not lease_seconds > 0:
        raise ValueError(f"lease_seconds must be > 0: {lease_seconds!r}")
    out = Path(out)
    db = Path(db) if db is not None else out / DB_NAME
    log = log if log is not None else sys.stderr
    for folder in (out, out / "checkpoints"):
        for path in clean_stale_temps(folder):
            print(f"[{preset.name}] removed {path} (a write killed midway)", file=log)
    con = connect(db, study.tables)
    owner = leases.Owner.me()
    try:
        leases.create(con)
        bad = study.table.scan(con, preset.name)
        _warn_invalid(study.table, bad)
        claims = _Claims(
            con,
            study,
            preset,
            out,
            owner,
            lease_seconds,
            {rowid: key for rowid, key, _ in bad},
            on_mismatch,
        )
        planned = claims.plan()[:max_tasks]
        total = len(planned)
        print(
            f"[{preset.name}] {total} tasks, {sum(len(t.tests) for t in planned)} "
            f"runs to do -> {db}",
            file=log,
        )
        executor: Executor[Task, Result]
        if ray_address is not None:
            executor = RayExecutor(study.run_task, ray_address, _ship)
        elif workers <= 0:
            executor = InlineExecutor(study.run_task)
        else:
            executor = PoolExecutor(study.run_task, workers)
        with leases.Heartbeat(db, owner, lease_seconds):
            stats = _loop(study, preset, claims, executor, max_tasks, total, log)
        return {**stats, "taken_over": claims.taken_over}
    finally:
        # Leases of tasks left unfinished (an interruption): free them now
        # rather than at their expiry. A kill -9 leaves them to the next run.
        with contextlib.suppress(sqlite3.Error):
            leases.release_all(con, owner)
        con.close()


def _loop(
    study: Study,
    preset: Any,
    claims: _Claims,
    executor: Executor[Task, Result],
    max_tasks: int | None,
    total: int,
    log: Any,
) -> dict[str, int]:
    """Claim, run and commit tasks until none is left that this runner may run."""
    poll = min(2.0, claims.ttl / 4)
    paths: dict[tuple[str, str, int], str | None] = {}
    stats = {"tasks": 0, "inserted": 0, "skipped_duplicates": 0}
    said_waiting = False
    t0 = time.perf_counter()
    aborted = True
    try:
        while True:
            busy = 0
            while executor.in_flight < executor.capacity and (
                max_tasks is None or stats["tasks"] < max_tasks
            ):
                task, busy = claims.claim()
                if task is None:
                    break
                paths[task.ident] = task.checkpoint
                stats["tasks"] += 1
                executor.submit(task)
            if executor.in_flight == 0:
                if not busy or (max_tasks is not None and stats["tasks"] >= max_tasks):
                    break
                if not said_waiting:
                    print(
                        f"[{preset.name}] waiting for {busy} task(s) leased by "
                        "another runner",
                        file=log,
                        flush=True,
                    )
                    said_waiting = True
                time.sleep(poll)
                continue
            res = executor.next_result(poll)
            if res is None:
                continue
            task = res.task
            path = paths.get(task.ident)
            if res.checkpoint is not None and path:
                from baselines.nets import save_checkpoint

                save_checkpoint(res.checkpoint, path)
            inserted, skipped = claims.finish(task, res.rows)
            stats["inserted"] += inserted
            stats["skipped_duplicates"] += skipped
            print(
                f"[{preset.name}] {stats['tasks'] - executor.in_flight}/{total} "
                f"{task.policy} train={task.train} rep={task.repetition}: "
                f"{len(res.rows)} runs ({time.perf_counter() - t0:.0f} s)",
                file=log,
                flush=True,
            )
        aborted = False
    finally:
        # An interruption (Ctrl-C, SIGTERM, an error) stops the workers at once.
        executor.close(abort=aborted)
    return stats
