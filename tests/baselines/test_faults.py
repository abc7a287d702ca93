"""Runners killed with ``kill -9`` and runners side by side, as real processes.

* Two runners on one database run every task once between them (leases).
* The ``tiny`` preset with a worker pool, its driver killed mid checkpoint
  write (the write held by ``baselines.learners.nets.PAUSE_ENV``) and after its first
  row, then restarted: the rows are those of an uninterrupted run (the hashes
  recorded in ``tests/data/golden.json``), no worker outlives its driver, and
  no temporary file is left.
"""

from __future__ import annotations

import collections
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from tests import golden

ROOT = Path(__file__).resolve().parents[2]
STORED = json.loads(golden.DATA.read_text())


def environment(**extra):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("SEGSWARM_PAUSE_CHECKPOINT_WRITE", None)
    return {**env, **extra}


def tagged(tag):
    """Processes (of any parent) whose environment carries ``tag``."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            environ = (proc / "environ").read_bytes()
        except OSError:  # gone, or not ours to read
            continue
        if f"FAULT_TAG={tag}".encode() in environ.split(b"\0"):
            found.append(int(proc.name))
    return found


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def rows_in(db):
    if not db.exists():
        return 0
    with sqlite3.connect(db, timeout=30) as con:
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:  # not created yet
            return 0


needs_proc = pytest.mark.skipif(
    not Path("/proc/self/environ").exists(), reason="orphans are found through /proc"
)


@needs_proc
def test_two_runners_on_one_database_run_each_task_once(tmp_path):
    db, out = tmp_path / "shared.sqlite", tmp_path / "out"
    out.mkdir()
    command = [
        sys.executable,
        "-c",
        "from tests.baselines.counting_study import main; main()",
        str(db),
        str(out),
    ]
    runners = [
        subprocess.Popen(
            [*command, "--workers", workers],
            env=environment(COUNTING_RUNNER=name),
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name, workers in (("a", "1"), ("b", "0"))
    ]
    (out / "go").touch()
    outputs = [r.communicate(timeout=120) for r in runners]
    assert [r.returncode for r in runners] == [0, 0], outputs
    executions = (db.parent / "executions.log").read_text().split("\n")[:-1]
    by_task = collections.Counter(line.split()[0] for line in executions)
    assert sorted(by_task) == [f"t{i:02d}" for i in range(16)]
    assert set(by_task.values()) == {1}  # no task ran twice
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT name, runner FROM counted").fetchall()
        left = con.execute("SELECT COUNT(*) FROM leases").fetchone()[0]
    assert sorted(n for n, _ in rows) == sorted(by_task)  # every row once
    assert dict(rows) == dict(line.split() for line in executions)
    runs_per_runner = collections.Counter(r for _, r in rows)
    assert set(runs_per_runner) == {"a", "b"}, runs_per_runner  # both worked
    assert left == 0


@needs_proc
def test_tiny_killed_mid_write_and_after_a_row_resumes_to_the_same_rows(tmp_path):
    pytest.importorskip("torchrl")
    out = tmp_path / "tiny"
    db = out / "segswarm.sqlite"
    pause = tmp_path / "pause"
    pause.mkdir()
    command = [sys.executable, "-m", "baselines.run", "--preset", "tiny"]
    command += ["--out", str(out), "--workers", "1", "--no-report"]
    tag = uuid.uuid4().hex

    def start(**extra):
        log = (tmp_path / f"run{len(list(tmp_path.glob('run*')))}.log").open("w")
        return subprocess.Popen(
            command,
            env=environment(FAULT_TAG=tag, **extra),
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=log,
            start_new_session=True,
        )

    def kill_driver(proc):
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        # Its worker dies with it (the parent-death signal, else its watchdog).
        wait_for(lambda: not tagged(tag), 15, "the orphaned workers to exit")

    # 1. Killed while the worker writes the first checkpoint.
    driver = start(SEGSWARM_PAUSE_CHECKPOINT_WRITE=str(pause))
    wait_for(lambda: list(pause.iterdir()), 120, "the paused checkpoint write")
    [note] = pause.iterdir()
    half_written = Path(note.read_text())
    kill_driver(driver)
    assert half_written.exists()  # the kill landed mid-write...
    assert not list(out.glob("checkpoints/*.pt"))  # ...and nothing was renamed
    assert rows_in(db) == 0

    # 2. Killed right after the first row; the restart cleaned the temporary.
    driver = start()
    wait_for(lambda: rows_in(db) > 0, 120, "the first row")
    kill_driver(driver)
    assert not half_written.exists()
    assert 0 < rows_in(db) < 12

    # 3. Run to the end (in the driver: a pool's resume is what 2 checked, and
    # it saves a worker's start-up): the rows of an uninterrupted pool run.
    done = subprocess.run(
        [*command, "--workers", "0"],
        env=environment(FAULT_TAG=tag),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "'skipped_duplicates': 0" in done.stderr
    want = {k: v for k, v in STORED.items() if k.startswith("preset:tiny:")}
    got = {f"preset:tiny:{k}": v for k, v in golden.rows_hash(db).items()}
    assert got == want
    assert not tagged(tag)
    assert [p.name for p in out.rglob("*.tmp")] == []
    assert sorted(p.name for p in out.glob("checkpoints/*")) == [
        "tiny-ddqn-5x1-r0.pt",
        "tiny-ddqn-5x1-r1.pt",
    ]
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM leases").fetchone()[0] == 0


WATCHED = """
import os, sys, time
sys.platform = "darwin"  # no parent-death signal: only the watchdog is left
from baselines.engine import executors
executors._worker_init(os.getppid())
print(os.getpid(), flush=True)
time.sleep(60)
"""

PARENT = """
import subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=sys.stdout)
time.sleep(60)
"""


@needs_proc
def test_a_worker_without_the_death_signal_exits_by_its_watchdog(tmp_path):
    from segswarm.files import pid_alive

    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT, WATCHED],
        env=environment(),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    worker = int(parent.stdout.readline())
    assert pid_alive(worker)
    time.sleep(0.6)  # a beat of the watchdog: it keeps running while the parent does
    assert pid_alive(worker)
    parent.kill()
    parent.wait()
    wait_for(lambda: not pid_alive(worker), 10, "the watchdog to stop the worker")
