"""The experiment engine: a results table, resume, plan, seeds, executors, progress.

An experiment is a *study* - a results table, a ``plan`` that lists the tasks
whose rows are missing, and a task function - run on one of its presets by
:func:`run`. The single-learner study (:mod:`baselines.paper_study`) and the
multi-agent study (:mod:`baselines.marl_study`) are two such studies; the
command line over both is :mod:`baselines.experiment`.

What the engine guarantees, whatever the study:

* **Every row once.** A row is keyed by its table's ``UNIQUE`` columns (the
  preset among them) and inserted in its own transaction. A restarted run asks
  the study to plan only the rows not there yet, so a killed run resumes
  without losing or duplicating results.
* **Learners are not retrained.** A task that trains saves its learner under
  its ``checkpoint`` path before testing it (local workers share the driver's
  disk; Ray workers send it back and the driver saves it). A later run loads
  it - after checking it was trained with the same settings.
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
import multiprocessing
import sqlite3
import sys
import time
from collections.abc import Callable, Generator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from baselines.common import derive_seed

DB_NAME = "segswarm.sqlite"  # the default database, in the output folder

# -- the results table ---------------------------------------------------------


@dataclass(frozen=True)
class Table:
    """A results table: its columns (name, SQL type), in order, and its key.

    Attributes:
        name: SQL table name.
        columns: ``(name, type)`` of every column, in table order.
        key: The columns of the ``UNIQUE`` constraint; ``preset`` among them.
    """

    name: str
    columns: tuple[tuple[str, str], ...]
    key: tuple[str, ...]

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

    def done_keys(self, con: sqlite3.Connection, preset: str) -> set[tuple[Any, ...]]:
        """Keys of the rows of ``preset`` already in the table."""
        cur = con.execute(
            f"SELECT {', '.join(self.key)} FROM {self.name} WHERE preset = ?",
            (preset,),
        )
        return {tuple(r) for r in cur}

    def insert(self, con: sqlite3.Connection, row: Mapping[str, Any]) -> bool:
        """Insert one row in its own transaction; False if its key was there."""
        names = self.names
        with con:  # one transaction per row: a kill loses at most the row in flight
            cur = con.execute(
                f"INSERT OR IGNORE INTO {self.name} ({', '.join(names)}) "
                f"VALUES ({', '.join('?' for _ in names)})",
                [row.get(n) for n in names],
            )
        return cur.rowcount == 1


def connect(db: str | Path, tables: Sequence[Table]) -> sqlite3.Connection:
    """Open (creating if needed) a results database with ``tables`` in it."""
    Path(db).parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(str(db), timeout=60.0)
    for table in tables:
        table.create(con)
    return con


def read_rows(
    db: str | Path, table: Table, preset: str | None = None
) -> list[dict[str, Any]]:
    """Every row of ``table`` (of ``preset``, if given) as a dict.

    The database is opened read-only: reading a stored database for a report
    never changes it. A missing file or table has no rows.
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
    finally:
        con.close()


@functools.cache
def env_version() -> str:
    """The segswarm version and a hash of its sources, once per process.

    The env and its scripted swarm may change between runs of a long grid; the
    hash in every row shows which rows were computed with the same code (a
    process keeps the modules it imported first, so it hashes once).
    """
    import hashlib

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


def learner_checkpoint(
    task: Task, train: Callable[[], dict[str, Any]], settings: Mapping[str, Any]
) -> tuple[dict[str, Any], bool]:
    """The task's learner: shipped with it, saved by an earlier run, or trained now.

    A learner trained now is saved at ``task.checkpoint`` when the task has one
    (local workers share the driver's disk). A saved learner is reused only if
    its config has every field of ``settings`` at the same value; anything else
    is an error, not a silent reuse.

    Returns:
        ``(checkpoint, for_driver)``: ``for_driver`` is true when the learner
        was trained here and not saved (the driver saves it).
    """
    ckpt = task.preloaded
    if ckpt is None and task.checkpoint and Path(task.checkpoint).exists():
        from baselines.nets import load_checkpoint

        ckpt = load_checkpoint(task.checkpoint)
    if ckpt is not None:
        cfg = ckpt.get("config", {})
        bad = {k: (cfg.get(k), v) for k, v in settings.items() if cfg.get(k) != v}
        if bad:
            raise ValueError(
                f"checkpoint {task.checkpoint} was trained with other settings "
                f"(field: (saved, wanted)) {bad}: delete it or use another --out"
            )
        return ckpt, False
    ckpt = train()
    if task.checkpoint:
        from baselines.nets import save_checkpoint

        save_checkpoint(ckpt, task.checkpoint)
        return ckpt, False
    return ckpt, True


# -- executors -----------------------------------------------------------------

Executor = Generator[Result, None, None]


def execute_inline(tasks: Sequence[Task], fn: Callable[[Task], Result]) -> Executor:
    """Run the tasks one after the other in this process."""
    for task in tasks:
        yield fn(task)


def execute_pool(
    tasks: Sequence[Task], fn: Callable[[Task], Result], workers: int
) -> Executor:
    """Run the tasks on ``workers`` local processes; yield results as they finish."""
    # spawn, not fork: torch's thread pools do not survive a fork safely.
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    pending: set[Future[Result]] = {pool.submit(fn, task) for task in tasks}
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                yield fut.result()
    except BaseException:
        # Interrupted (Ctrl-C, kill, the consumer closing us): drop the queue and
        # stop the workers now instead of waiting for their tasks.
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()  # no public API stops a running task
        raise
    pool.shutdown()


def execute_ray(
    tasks: Sequence[Task], fn: Callable[[Task], Result], address: str
) -> Executor:
    """Run the tasks on a Ray cluster (one CPU each); yield results as they finish."""
    try:
        import ray
    except ImportError as err:
        raise SystemExit(
            "--ray needs Ray on this machine and the cluster: pip install 'ray>=2.9'"
        ) from err
    ray.init(address=None if address == "local" else address, ignore_reinit_error=True)
    remote = ray.remote(num_cpus=1)(fn)
    pending = {remote.remote(task): task for task in tasks}
    try:
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                pending.pop(ref)
                yield ray.get(ref)
    except BaseException:
        for ref in pending:
            ray.cancel(ref)
        raise


def _ship(task: Task) -> Task:
    """The task as a worker without our disk gets it: the saved learner inside."""
    if not task.checkpoint:
        return task
    preloaded = None
    if Path(task.checkpoint).exists():
        from baselines.nets import load_checkpoint

        preloaded = load_checkpoint(task.checkpoint)
    return dataclasses.replace(task, preloaded=preloaded, checkpoint=None)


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

    Returns:
        ``{"tasks": ..., "inserted": ..., "skipped_duplicates": ...}``.
    """
    out = Path(out)
    db = Path(db) if db is not None else out / DB_NAME
    log = log if log is not None else sys.stderr
    con = connect(db, study.tables)
    try:
        planned = study.plan(preset, study.table.done_keys(con, preset.name), out)
        planned = [
            dataclasses.replace(
                t,
                seeds=tuple(
                    eval_seed(study.seed_tag, preset.seed, t.repetition, *test)
                    for test in t.tests
                ),
            )
            for t in planned[:max_tasks]
        ]
        paths = {t.ident: t.checkpoint for t in planned}
        n_runs = sum(len(t.tests) for t in planned)
        print(
            f"[{preset.name}] {len(planned)} tasks, {n_runs} runs to do -> {db}",
            file=log,
        )
        results: Executor
        if ray_address is not None:
            results = execute_ray(
                [_ship(t) for t in planned], study.run_task, ray_address
            )
        elif workers <= 0:
            results = execute_inline(planned, study.run_task)
        else:
            results = execute_pool(planned, study.run_task, workers)
        inserted = skipped = 0
        t0 = time.perf_counter()
        # closing(): an interruption here stops the workers at once, not at exit.
        with contextlib.closing(results):
            for i, res in enumerate(results, 1):
                task = res.task
                path = paths.get(task.ident)
                if res.checkpoint is not None and path:
                    from baselines.nets import save_checkpoint

                    save_checkpoint(res.checkpoint, path)
                for row in res.rows:
                    if study.table.insert(con, row):
                        inserted += 1
                    else:
                        skipped += 1
                print(
                    f"[{preset.name}] {i}/{len(planned)} {task.policy} "
                    f"train={task.train} rep={task.repetition}: "
                    f"{len(res.rows)} runs ({time.perf_counter() - t0:.0f} s)",
                    file=log,
                    flush=True,
                )
        return {
            "tasks": len(planned),
            "inserted": inserted,
            "skipped_duplicates": skipped,
        }
    finally:
        con.close()
