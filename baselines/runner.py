"""The paper's experiment grid (SPEC §6): Fixed and Extrapolation, resumable.

For every training setup S of a preset and every repetition, one learner is
trained on S (local sensing, as in the paper), then tested for K episodes on S
(*Fixed*) and on every larger setup T of the preset (*Extrapolation*: at least
as many robots per group and groups), under each sensing mode of the preset. The
heuristics (:mod:`baselines.heuristics`) are tested on the same episodes (the
same seeds) of every test setup, so they sit in the same tables.

Every run - one (train setup, repetition, test setup, sensing, policy) - is one
row of a SQLite table with that unique key (plus the preset), written in its own
transaction. A restarted command skips the rows already there, so a killed run
resumes without losing or duplicating results; a learner whose checkpoint was
saved before the kill is not retrained.

Run a preset end to end (train, test, print the table, write plots)::

    python -m baselines.runner --preset quick --out results/quick

``--workers N`` runs N tasks at once on a local process pool; ``--ray
[ADDRESS]`` sends them to a Ray cluster instead (``pip install ray``; every node
needs segswarm installed with the ``[train]`` extra).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import multiprocessing
import signal
import sqlite3
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.common import Setup, derive_seed
from baselines.evaluate import evaluate, summarise
from baselines.heuristics import make_heuristic

LEARNER = "ddqn"
NO_TRAINING = "-"  # train_setup of the heuristics' rows


# -- presets ---------------------------------------------------------------------


def _grid(robots: Iterable[int], groups: Iterable[int]) -> tuple[Setup, ...]:
    return tuple(Setup(r, g) for r in robots for g in groups)


@dataclass(frozen=True)
class Preset:
    """A grid of experiments.

    Attributes:
        name: Preset name (part of every row's key).
        train_setups: Setups a learner is trained on.
        test_setups: Setups tested; each learner is tested on those at least as
            large as its training setup.
        repetitions: Independent trainings per setup (the paper: 30).
        episodes: Test episodes per run (the paper: 100).
        sensings: Sensing modes the learners are tested under.
        heuristic_sensings: Sensing modes the heuristics are tested under.
        heuristics: Heuristic policies in the tables.
        ddqn: Overrides of :class:`baselines.ddqn.DDQNConfig` fields.
        seed: Base seed of the whole grid.
    """

    name: str
    train_setups: tuple[Setup, ...]
    test_setups: tuple[Setup, ...]
    repetitions: int
    episodes: int
    sensings: tuple[str, ...] = ("local", "global")
    heuristic_sensings: tuple[str, ...] = ("local",)
    heuristics: tuple[str, ...] = ("random", "goal", "follow")
    ddqn: dict[str, Any] = field(default_factory=dict)
    seed: int = 0

    def tests_for(self, train: Setup) -> list[Setup]:
        """The test setups of a learner trained on ``train`` (Fixed first)."""
        larger = [t for t in self.test_setups if t.is_larger_or_equal(train)]
        return sorted(larger, key=lambda t: (t != train, t.groups, t.robots))


PRESETS: dict[str, Preset] = {
    "tiny": Preset(  # for tests: seconds, not minutes
        name="tiny",
        train_setups=(Setup(5, 1),),
        test_setups=(Setup(5, 1), Setup(5, 2)),
        repetitions=2,
        episodes=2,
        sensings=("local",),
        heuristics=("random", "goal"),
        ddqn={
            "total_frames": 300,
            "init_random_frames": 100,
            "frames_per_batch": 50,
            "updates_per_batch": 2,
            "batch_size": 32,
            "eval_episodes": 0,
        },
    ),
    "quick": Preset(  # <= 15 minutes on 2 cores, one worker
        name="quick",
        train_setups=(Setup(5, 1), Setup(5, 2)),
        test_setups=(*_grid((5, 10), (1, 2)), Setup(5, 3)),
        repetitions=3,
        episodes=50,
        ddqn={"total_frames": 30_000, "eval_every": 30_000, "eval_episodes": 0},
    ),
    "paper-small": Preset(  # <= 2 hours on 2 cores, one worker
        name="paper-small",
        train_setups=_grid((5, 10), (1, 2, 3)),
        test_setups=_grid((5, 10, 15, 20), (1, 2, 3, 4)),
        repetitions=3,
        episodes=50,
        ddqn={"total_frames": 40_000, "eval_every": 40_000, "eval_episodes": 0},
    ),
    "paper": Preset(  # the full protocol, for a cluster
        name="paper",
        train_setups=_grid((5, 10, 15, 20, 25), (1, 2, 3, 4, 8)),
        test_setups=_grid((5, 10, 15, 20, 25), (1, 2, 3, 4, 8)),
        repetitions=30,
        episodes=100,
        heuristic_sensings=("local", "global"),
        ddqn={"total_frames": 200_000, "eval_every": 50_000},
    ),
}


# -- the database ----------------------------------------------------------------

COLUMNS = (
    ("preset", "TEXT NOT NULL"),
    ("train_setup", "TEXT NOT NULL"),
    ("repetition", "INTEGER NOT NULL"),
    ("test_setup", "TEXT NOT NULL"),
    ("sensing", "TEXT NOT NULL"),
    ("policy", "TEXT NOT NULL"),
    ("episodes", "INTEGER"),
    ("success", "INTEGER"),
    ("collision", "INTEGER"),
    ("lost", "INTEGER"),
    ("captured", "INTEGER"),
    ("timeout", "INTEGER"),
    ("mean_steps", "REAL"),
    ("mean_return", "REAL"),
    ("mean_segregated", "REAL"),
    ("explored_states", "INTEGER"),
    ("train_frames", "INTEGER"),
    ("train_seconds", "REAL"),
    ("train_fps", "REAL"),
    ("eval_seconds", "REAL"),
    ("eval_seed", "INTEGER"),
    ("outcomes", "TEXT"),  # JSON list: the outcome code of every episode
    ("created", "REAL"),
    ("env_version", "TEXT"),  # segswarm version + hash of its sources
)
KEY = ("preset", "train_setup", "repetition", "test_setup", "sensing", "policy")


def connect(db: str | Path) -> sqlite3.Connection:
    """Open (creating if needed) the results database."""
    Path(db).parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(str(db), timeout=60.0)
    cols = ", ".join(f"{n} {t}" for n, t in COLUMNS)
    con.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols}, UNIQUE ({', '.join(KEY)}))")
    have = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
    for name, kind in COLUMNS:  # a database from an older runner gains new columns
        if name not in have:
            con.execute(f"ALTER TABLE runs ADD COLUMN {name} {kind}")
    con.commit()
    return con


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


def done_keys(con: sqlite3.Connection, preset: str) -> set[tuple[Any, ...]]:
    """Keys of the rows of ``preset`` already in the database."""
    cur = con.execute(f"SELECT {', '.join(KEY)} FROM runs WHERE preset = ?", (preset,))
    return {tuple(r) for r in cur}


def insert_row(con: sqlite3.Connection, row: dict[str, Any]) -> bool:
    """Insert one run in its own transaction; False if its key was there."""
    names = [n for n, _ in COLUMNS]
    with con:  # one transaction per row: a kill loses at most the row in flight
        cur = con.execute(
            f"INSERT OR IGNORE INTO runs ({', '.join(names)}) "
            f"VALUES ({', '.join('?' for _ in names)})",
            [row.get(n) for n in names],
        )
    return cur.rowcount == 1


def read_rows(db: str | Path, preset: str | None = None) -> list[dict[str, Any]]:
    """Every row (of ``preset``, if given) as a dict."""
    con = connect(db)
    con.row_factory = sqlite3.Row
    try:
        if preset is None:
            cur = con.execute("SELECT * FROM runs")
        else:
            cur = con.execute("SELECT * FROM runs WHERE preset = ?", (preset,))
        return [dict(r) for r in cur]
    finally:
        con.close()


# -- tasks -----------------------------------------------------------------------


@dataclass(frozen=True)
class Task:
    """One unit of work: train (or load) a learner and test it, or test a heuristic.

    Attributes:
        preset: Preset name.
        policy: ``"ddqn"`` or a heuristic name.
        train_setup: Training setup name (``"-"`` for heuristics).
        repetition: Repetition index.
        tests: (test setup name, sensing) pairs still missing from the database.
        episodes: Episodes per test.
        seed: Training seed.
        ddqn: DDQNConfig overrides.
        checkpoint: A checkpoint file to load instead of training, if it exists.
        save_checkpoint: Where the worker saves the trained learner (local runs).
        preloaded: The checkpoint itself, sent along to workers that do not
            share the driver's disk (Ray).
    """

    preset: str
    policy: str
    train_setup: str
    repetition: int
    tests: tuple[tuple[str, str], ...]
    episodes: int
    seed: int
    ddqn: dict[str, Any] = field(default_factory=dict)
    checkpoint: str | None = None
    save_checkpoint: str | None = None
    preloaded: dict[str, Any] | None = None


def eval_seed(preset: Preset, repetition: int, test: str, sensing: str) -> int:
    """The first episode seed of a test: shared by every policy (common numbers)."""
    return derive_seed("eval", preset.seed, repetition, test, sensing) % 1_000_000_000


def plan(preset: Preset, done: set[tuple[Any, ...]], out: Path) -> list[Task]:
    """The tasks whose rows are not all in ``done``, repetition by repetition.

    Repetition 0 of every setup and policy comes first, so a partial run (a time
    limit, ``--max-tasks``) covers the whole grid once before it repeats.
    """
    tasks = []
    for rep in range(preset.repetitions):
        for train in preset.train_setups:
            tests = tuple(
                (t.name, s)
                for t in preset.tests_for(train)
                for s in preset.sensings
                if (preset.name, train.name, rep, t.name, s, LEARNER) not in done
            )
            if tests:
                ckpt = out / "checkpoints" / f"{LEARNER}-{train.name}-r{rep}.pt"
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=LEARNER,
                        train_setup=train.name,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("train", preset.seed, train.name, rep),
                        ddqn=dict(preset.ddqn),
                        checkpoint=str(ckpt),
                    )
                )
        for name in preset.heuristics:
            tests = tuple(
                (t.name, s)
                for t in preset.test_setups
                for s in preset.heuristic_sensings
                if (preset.name, NO_TRAINING, rep, t.name, s, name) not in done
            )
            if tests:
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=name,
                        train_setup=NO_TRAINING,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("heuristic", preset.seed, name, rep),
                    )
                )
    return tasks


def run_task(task: Task, seeds: dict[tuple[str, str], int]) -> dict[str, Any]:
    """Do one task (in a worker); return its rows and, if trained, its checkpoint.

    Args:
        task: What to do.
        seeds: First episode seed of every (test setup, sensing) in the task.

    Returns:
        ``{"rows": [...], "checkpoint": dict | None}``.
    """
    ckpt: dict[str, Any] | None = None
    extra: dict[str, Any] = {}
    if task.policy == LEARNER:
        policy, ckpt, trained = _learner(task)
        observation = ckpt["config"]["observation"]
        extra = {
            "explored_states": ckpt["explored_states"],
            "train_frames": ckpt["frames"],
            "train_seconds": ckpt["train_seconds"],
            "train_fps": ckpt["fps"],
        }
        if not trained:
            ckpt = None  # already saved: nothing for the caller to write
    else:
        policy = make_heuristic(task.policy, seed=task.seed)
        observation = "paper"
    rows = []
    version = env_version()
    for test, sensing in task.tests:
        t0 = time.perf_counter()
        seed = seeds[(test, sensing)]
        records = evaluate(
            policy,
            Setup.parse(test),
            task.episodes,
            seed=seed,
            sensing=sensing,
            observation=observation,
        )
        s = summarise(records)
        rows.append(
            {
                "preset": task.preset,
                "train_setup": task.train_setup,
                "repetition": task.repetition,
                "test_setup": test,
                "sensing": sensing,
                "policy": task.policy,
                "episodes": s["episodes"],
                **{k: s[k] for k in ("success", "collision", "lost", "captured")},
                "timeout": s["timeout"],
                "mean_steps": s["mean_steps"],
                "mean_return": s["mean_ret"],
                "mean_segregated": s["mean_segregated"],
                "eval_seconds": time.perf_counter() - t0,
                "eval_seed": seed,
                "outcomes": json.dumps([r.outcome for r in records]),
                "created": time.time(),
                "env_version": version,
                **extra,
            }
        )
    return {"task": task, "rows": rows, "checkpoint": ckpt}


def _learner(task: Task) -> tuple[Any, dict[str, Any], bool]:
    import torch

    from baselines.ddqn import DDQNConfig, policy_from_checkpoint, save_checkpoint
    from baselines.ddqn import train as train_ddqn

    if task.preloaded is not None:
        return policy_from_checkpoint(task.preloaded), task.preloaded, False
    if task.checkpoint and Path(task.checkpoint).exists():
        ckpt = torch.load(task.checkpoint, map_location="cpu", weights_only=True)
        return policy_from_checkpoint(ckpt), ckpt, False
    cfg = DDQNConfig(
        **{**task.ddqn, "setup": task.train_setup, "seed": task.seed, "progress": False}
    )
    ckpt = train_ddqn(cfg)
    if task.save_checkpoint:
        save_checkpoint(ckpt, task.save_checkpoint)
        return policy_from_checkpoint(ckpt), ckpt, False
    return policy_from_checkpoint(ckpt), ckpt, True


def _preload(task: Task) -> Task:
    if task.policy != LEARNER or not task.checkpoint:
        return task
    if not Path(task.checkpoint).exists():
        return task
    import torch

    ckpt = torch.load(task.checkpoint, map_location="cpu", weights_only=True)
    return dataclasses.replace(task, preloaded=ckpt)


def _task_seeds(preset: Preset, task: Task) -> dict[tuple[str, str], int]:
    return {(t, s): eval_seed(preset, task.repetition, t, s) for t, s in task.tests}


# -- executors ---------------------------------------------------------------------


# Each executor runs ``fn(task, seeds)`` for every job: ``run_task`` here, the
# MARL study's own task function in :mod:`baselines.marl_study`.


def _execute_inline(
    jobs: Sequence[tuple[Any, dict[Any, int]]], fn: Any = None
) -> Iterator[dict[str, Any]]:
    fn = fn or run_task
    for task, seeds in jobs:
        yield fn(task, seeds)


def _execute_pool(
    jobs: Sequence[tuple[Any, dict[Any, int]]], workers: int, fn: Any = None
) -> Iterator[dict[str, Any]]:
    fn = fn or run_task
    # spawn, not fork: torch's thread pools do not survive a fork safely.
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    pending: set[Future[dict[str, Any]]] = {
        pool.submit(fn, task, seeds) for task, seeds in jobs
    }
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                yield fut.result()
    except BaseException:
        # Interrupted (Ctrl-C, kill): drop the queue and stop the workers now
        # instead of waiting for their tasks; the finished rows are committed.
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()  # no public API stops a running task
        raise
    pool.shutdown()


def _execute_ray(
    jobs: Sequence[tuple[Any, dict[Any, int]]], address: str, fn: Any = None
) -> Iterator[dict[str, Any]]:
    fn = fn or run_task
    try:
        import ray
    except ImportError as err:
        raise SystemExit(
            "--ray needs Ray on this machine and the cluster: pip install 'ray>=2.9'"
        ) from err
    ray.init(address=None if address == "local" else address, ignore_reinit_error=True)
    remote = ray.remote(num_cpus=1)(fn)
    pending = {remote.remote(task, seeds): task for task, seeds in jobs}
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


# -- the grid ---------------------------------------------------------------------


def run_preset(
    preset: Preset,
    out: str | Path,
    *,
    db: str | Path | None = None,
    workers: int = 1,
    ray_address: str | None = None,
    max_tasks: int | None = None,
    log: Any = sys.stderr,
) -> dict[str, int]:
    """Run every missing task of ``preset``; write rows and checkpoints.

    Args:
        preset: The grid.
        out: Output folder (checkpoints, default database, report).
        db: Database path (default ``out/segswarm.sqlite``).
        workers: Local processes; 0 runs tasks in this process.
        ray_address: Run on Ray at this address (``"auto"``, ``"local"``...).
        max_tasks: Stop after this many tasks (a deliberate partial run).
        log: Where progress lines go.

    Returns:
        ``{"tasks": ..., "inserted": ..., "skipped_duplicates": ...}``.
    """
    out = Path(out)
    db = Path(db) if db is not None else out / "segswarm.sqlite"
    con = connect(db)
    try:
        tasks = plan(preset, done_keys(con, preset.name), out)
        if max_tasks is not None:
            tasks = tasks[:max_tasks]
        local = ray_address is None
        if local:  # workers share this disk: each saves its learner before testing
            tasks = [
                dataclasses.replace(t, save_checkpoint=t.checkpoint)
                if t.policy == LEARNER
                else t
                for t in tasks
            ]
        else:  # remote workers cannot read our disk: ship saved learners along
            tasks = [_preload(t) for t in tasks]
        jobs = [(t, _task_seeds(preset, t)) for t in tasks]
        n_runs = sum(len(t.tests) for t in tasks)
        print(
            f"[{preset.name}] {len(tasks)} tasks, {n_runs} runs to do -> {db}",
            file=log,
        )
        if ray_address is not None:
            results = _execute_ray(jobs, ray_address)
        elif workers <= 0:
            results = _execute_inline(jobs)
        else:
            results = _execute_pool(jobs, workers)
        inserted = skipped = 0
        t0 = time.perf_counter()
        for i, res in enumerate(results, 1):
            task = res["task"]
            if res["checkpoint"] is not None and task.checkpoint:
                from baselines.ddqn import save_checkpoint

                save_checkpoint(res["checkpoint"], task.checkpoint)
            for row in res["rows"]:
                if insert_row(con, row):
                    inserted += 1
                else:
                    skipped += 1
            print(
                f"[{preset.name}] {i}/{len(tasks)} {task.policy} "
                f"train={task.train_setup} rep={task.repetition}: "
                f"{len(res['rows'])} runs ({time.perf_counter() - t0:.0f} s)",
                file=log,
                flush=True,
            )
        return {
            "tasks": len(tasks),
            "inserted": inserted,
            "skipped_duplicates": skipped,
        }
    finally:
        con.close()


def _main_marl(args: argparse.Namespace) -> int:
    from baselines.marl_study import MARL_PRESETS, report, run_marl_preset

    preset = MARL_PRESETS[args.preset]
    out = Path(args.out or f"results/{preset.name}")
    db = Path(args.db) if args.db else out / "segswarm.sqlite"
    t0 = time.perf_counter()
    stats = run_marl_preset(
        preset,
        out,
        db=db,
        workers=args.workers,
        ray_address=args.ray,
        max_tasks=args.max_tasks,
    )
    print(
        f"[{preset.name}] {stats} in {time.perf_counter() - t0:.0f} s", file=sys.stderr
    )
    if not args.no_report:
        print(report(db, out, preset=preset.name))
    return 0


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run a preset end to end and print the results table."""
    parser = argparse.ArgumentParser(
        description="Fixed / Extrapolation experiment grid of the paper (resumable)."
    )
    from baselines.marl_study import MARL_PRESETS

    parser.add_argument(
        "--preset",
        default="quick",
        choices=sorted(PRESETS) + sorted(MARL_PRESETS),
        help="single-learner grids: "
        + ", ".join(sorted(PRESETS))
        + "; multi-agent studies (baselines.marl_study): "
        + ", ".join(sorted(MARL_PRESETS)),
    )
    parser.add_argument("--out", default=None, help="output folder (results/PRESET)")
    parser.add_argument("--db", default=None, help="SQLite path (OUT/segswarm.sqlite)")
    parser.add_argument(
        "--workers", type=int, default=1, help="local processes (0: this process)"
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const="auto",
        default=None,
        metavar="ADDRESS",
        help="run on a Ray cluster (default address: auto; 'local' starts one)",
    )
    parser.add_argument(
        "--max-tasks", type=int, default=None, help="stop after N tasks (partial run)"
    )
    parser.add_argument(
        "--no-report", action="store_true", help="skip the table and plots"
    )
    args = parser.parse_args(argv)
    # A kill (SIGTERM) stops the workers and keeps every committed row, as Ctrl-C.
    signal.signal(signal.SIGTERM, _interrupt)
    if args.preset in MARL_PRESETS:
        return _main_marl(args)
    preset = PRESETS[args.preset]
    out = Path(args.out or f"results/{preset.name}")
    db = Path(args.db) if args.db else out / "segswarm.sqlite"
    t0 = time.perf_counter()
    stats = run_preset(
        preset,
        out,
        db=db,
        workers=args.workers,
        ray_address=args.ray,
        max_tasks=args.max_tasks,
    )
    wall = time.perf_counter() - t0
    print(f"[{preset.name}] {stats} in {wall:.0f} s", file=sys.stderr)
    if not args.no_report:
        from baselines.analysis import report

        print(report(db, out, preset=preset.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
