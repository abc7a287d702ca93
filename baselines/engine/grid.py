"""The experiment engine: a results table, resume, plan, seeds, executors, progress.

An experiment is a *study* - a results table, a ``plan`` that lists the tasks
whose rows are missing, and a task function - run on one of its presets by
:func:`run`. Every study of :mod:`baselines.studies` is one (the paper's
single-learner grid, the multi-agent study, the task suite); the engine knows
none of them, nor any algorithm (the import contracts check it), and the
command line over all of them is :mod:`baselines.cli`. The results database
is :mod:`baselines.engine.results`; the checkpoints a task reuses, and when, are
:mod:`baselines.engine.checkpoints`.

What the engine guarantees, whatever the study:

* **Every row once.** A row is keyed by its table's ``UNIQUE`` columns (the
  preset among them); a task's rows are inserted together, in one transaction.
  A restarted run asks the study to plan only the rows not there yet, so a
  killed run resumes without losing or duplicating results.
* **Only valid rows count.** A row with a required column NULL, counts that do
  not add up or a malformed outcome list (a hand edit, a foreign writer) is not
  done: it is redone, and replaced, with a warning naming its key.
* **No task twice, even with several runners on one database.** A runner
  leases a task in the database before running it (:mod:`baselines.engine.leases`)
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

import dataclasses
import fnmatch
import sqlite3
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.engine import leases
from baselines.engine.executors import (
    Executor,
    InlineExecutor,
    PoolExecutor,
    RayExecutor,
)
from baselines.engine.results import GridWarning, Table, connect, transaction
from baselines.engine.tasks import Preset as Preset
from baselines.engine.tasks import Result as Result
from baselines.engine.tasks import Study as Study
from baselines.engine.tasks import Task as Task
from baselines.engine.tasks import eval_seed as eval_seed
from baselines.progress import Progress
from segswarm.files import TEMP_PATTERN, clean_stale_temps
from segswarm.setups import format_setup

DB_NAME = "segswarm.sqlite"  # the default database, in the output folder
ON_MISMATCH = ("retrain", "refuse")
RELEASE_SECONDS = 5.0  # how long a run that failed tries to release its leases


def _ship(task: Task) -> Task:
    """The task as a worker without our disk gets it: the saved learner inside."""
    if not task.checkpoint:
        return task
    preloaded = None
    if Path(task.checkpoint).exists():
        from baselines.learners.nets import load_checkpoint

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
    folder: Path  # the database's: the learners go under its checkpoints/
    owner: leases.Owner
    ttl: float
    invalid: dict[int, tuple[Any, ...]]  # rowid -> key of the invalid rows seen
    on_mismatch: str
    only: tuple[str, ...] = ()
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
        return selected(self.study.plan(self.preset, done, self.folder), self.only)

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


def selected(tasks: Sequence[Task], only: Sequence[str]) -> list[Task]:
    """The tasks whose training or policy matches a shell pattern of ``only``.

    A task's training is ``task:setup`` in the suite, a setup or a team
    elsewhere; an empty ``only`` keeps every task.
    """
    if not only:
        return list(tasks)
    return [
        t
        for t in tasks
        if any(
            fnmatch.fnmatchcase(t.train, p) or fnmatch.fnmatchcase(t.policy, p)
            for p in only
        )
    ]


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


def _say_learners_left_behind(
    old: Path, learners: Path, preset: str, every: Sequence[Task], log: Any
) -> None:
    """Name the preset's learners an older runner left where this one won't look.

    Runners before the learners moved beside the database kept them under
    ``OUT/checkpoints`` whatever ``--db`` said; one resumed with ``--db``
    elsewhere would train them again where their rows are not all written, and
    the re-tests and curves, which read a row's learner beside the database,
    would not find them. ``every`` is the preset's whole plan (every task, done
    or not): its learners' exact file names are the preset's, so a file of
    another preset whose name begins with this one's (``suite-maps-...``
    beside ``suite``) is not counted.
    """
    if old.resolve() == learners.resolve() or not old.is_dir():
        return
    names = {Path(t.checkpoint).name for t in every if t.checkpoint is not None}
    behind = sorted(
        n for n in names if (old / n).exists() and not (learners / n).exists()
    )
    if behind:
        print(
            f"[{preset}] {len(behind)} learner(s) in {old} are not in {learners}, "
            "beside the database, where this run keeps and looks for them (e.g. "
            f"{behind[0]}): copy them there, or any whose rows are not all "
            "written is trained again",
            file=log,
        )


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
    only: Sequence[str] = (),
) -> dict[str, int]:
    """Run every missing task of ``preset``; write its rows and learners.

    Args:
        study: What to run.
        preset: Which of its grids.
        out: Output folder (default database, report).
        db: Database path (default ``out/segswarm.sqlite``). The learners are
            kept beside it, under ``checkpoints/`` in its folder (``out``'s by
            default), so that a database and its learners travel together.
        workers: Local processes; 0 runs tasks in this process.
        ray_address: Run on Ray at this address (``"auto"``, ``"local"``...).
        max_tasks: Stop after this many tasks (a deliberate partial run).
        log: Where progress lines go (default: ``sys.stderr`` at call time).
        on_mismatch: A saved learner that does not match its task (or cannot
            be read): ``"retrain"`` it, or ``"refuse"`` (raise ``ValueError``).
        lease_seconds: Lifetime of this runner's leases, renewed every quarter
            of it; another host takes a task over that long after a crash.
        only: Run only the tasks whose training or policy matches one of these
            shell patterns (``"unassisted:*"``, ``"rule-search"``); the rest of
            the preset stays to do. Empty: every task.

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
    learners = db.parent / "checkpoints"
    for folder in dict.fromkeys((out, out / "checkpoints", learners)):
        for path in clean_stale_temps(folder):
            print(f"[{preset.name}] removed {path} (a write killed midway)", file=log)
    patterns = (only,) if isinstance(only, str) else tuple(only)
    con = connect(db, study.tables)
    owner = leases.Owner.me()
    try:
        bad = study.table.scan(con, preset.name)
        _warn_invalid(study.table, bad)
        claims = _Claims(
            con,
            study,
            preset,
            db.parent,
            owner,
            lease_seconds,
            {rowid: key for rowid, key, _ in bad},
            on_mismatch,
            patterns,
        )
        every = study.plan(preset, set(), db.parent)
        for pattern in patterns:
            if not selected(every, (pattern,)):
                names = sorted({t.train for t in every} | {t.policy for t in every})
                print(
                    f"[{preset.name}] --only {pattern!r} matches no task of the "
                    f"preset (its trainings and policies: {', '.join(names)})",
                    file=log,
                )
        _say_learners_left_behind(
            out / "checkpoints", learners, preset.name, every, log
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
        temps = (out / "checkpoints", learners)
        _release_leases(con, owner, db, preset.name, temps, log)
        con.close()
        if sys.exc_info()[0] is not None:
            # Stopped by an error: pool workers torn down mid-write leave
            # their temporaries; remove them once those workers have exited.
            _clean_stopped_writers(temps)


def _clean_stopped_writers(temps: Sequence[Path]) -> None:
    """Remove temporaries in ``temps`` as their writers exit (a few seconds at most)."""
    deadline = time.monotonic() + RELEASE_SECONDS
    while True:
        for folder in temps:
            clean_stale_temps(folder)
        left = [
            p
            for folder in dict.fromkeys(temps)
            if folder.is_dir()
            for p in folder.iterdir()
            if TEMP_PATTERN.match(p.name)
        ]
        if not left or time.monotonic() >= deadline:
            return
        time.sleep(0.1)


def _release_leases(
    con: sqlite3.Connection,
    owner: leases.Owner,
    db: Path,
    preset: str,
    temps: Sequence[Path],
    log: Any,
) -> None:
    """Free the leases of tasks left unfinished (an interruption, an error).

    Freed now rather than at their expiry; a kill -9 leaves them to the next
    run. A release the database refuses (its disk full) is tried again for a
    few seconds, each time once the temporary files in ``temps`` of writers
    now gone are removed: workers stopped midway leave theirs, which may be
    what fills the disk. A database that still takes no write keeps the
    leases, and the log says so.
    """
    deadline = time.monotonic() + RELEASE_SECONDS
    while True:
        try:
            if leases.count(con, owner):
                leases.release_all(con, owner)
            return
        except sqlite3.Error as err:
            removed = [p for folder in temps for p in clean_stale_temps(folder)]
            if removed or time.monotonic() < deadline:
                if not removed:  # the stopped workers may not have exited yet
                    time.sleep(0.1)
                continue
            print(
                f"[{preset}] this runner's leases in {db} are left ({err}): they "
                "stop counting when this process exits (on another host, at "
                "their expiry)",
                file=log,
            )
            return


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
    bar = Progress(total, preset.name, stream=log)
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
                    bar.message(
                        f"[{preset.name}] waiting for {busy} task(s) leased by "
                        "another runner"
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
                from baselines.learners.nets import save_checkpoint

                save_checkpoint(res.checkpoint, path)
            inserted, skipped = claims.finish(task, res.rows)
            stats["inserted"] += inserted
            stats["skipped_duplicates"] += skipped
            bar.update(
                note=f"{task.policy} train={_shown(task.train)} "
                f"rep={task.repetition}: {len(res.rows)} runs"
            )
        aborted = False
    finally:
        bar.close()
        # An interruption (Ctrl-C, SIGTERM, an error) stops the workers at once.
        executor.close(abort=aborted)
    return stats


def _shown(key: str) -> str:
    """A stored setup or team key as shown (``5x2/k2`` -> ``5r×2g/k2``)."""
    head, sep, rest = key.partition("/")
    r, x, g = head.partition("x")
    if x and r.isdigit() and g.isdigit():
        return format_setup(int(r), int(g)) + sep + rest
    return key
