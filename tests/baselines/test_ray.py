"""The ``--ray`` path on a real Ray: the pool's rows, and a worker killed mid-task.

One local Ray cluster serves the whole module (2 CPUs, no dashboard), started by
this process with the job's runtime env (the driver's code shipped). The
command-line runs connect to it as a second driver, by address and through
``RAY_ADDRESS``, the way a run reaches a cluster started with ``ray start``.

The expected rows are the hashes in ``tests/data/golden.json``: those of the
process pool (``tests/test_golden.py`` runs the same presets through
``--workers 1`` and checks them), read with plain sqlite3, timing columns left
out (``tests.golden.rows_hash``).
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from baselines.engine import executors, grid, results
from baselines.studies.paper import study as paper_study
from tests import golden

ray = pytest.importorskip(
    "ray", reason="the Ray tests need the [ray] extra: pip install -e '.[ray]'"
)
pytest.importorskip("torchrl")

ROOT = Path(__file__).resolve().parents[2]
STORED = json.loads(golden.DATA.read_text())


@pytest.fixture(scope="module")
def cluster():
    """The address of a local 2-CPU Ray cluster, running for the module."""
    if ray.is_initialized():  # pragma: no cover - another module's leftover
        ray.shutdown()
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env=executors.ray_runtime_env(),
    )
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


def stored(preset):
    return {k: v for k, v in STORED.items() if k.startswith(f"preset:{preset}:")}


def hashed(preset, db):
    return {f"preset:{preset}:{k}": v for k, v in golden.rows_hash(db).items()}


def leases_left(db):
    with sqlite3.connect(db) as con:
        return con.execute("SELECT COUNT(*) FROM leases").fetchone()[0]


@pytest.mark.parametrize("preset, reach", [("tiny", "--ray"), ("marl-tiny", "env")])
def test_tiny_presets_through_ray_give_the_pools_rows(cluster, tmp_path, preset, reach):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("RAY_ADDRESS", None)
    command = [sys.executable, "-m", "baselines.run", "--preset", preset]
    command += ["--out", str(out), "--no-report", "--ray"]
    if reach == "--ray":
        command.append(cluster)
    else:  # a bare --ray is Ray's "auto": RAY_ADDRESS names the cluster
        env["RAY_ADDRESS"] = cluster
    done = subprocess.run(
        command, env=env, cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    db = out / grid.DB_NAME
    assert hashed(preset, db) == stored(preset)
    assert leases_left(db) == 0
    # The workers ran the driver's code: the rows carry this checkout's version.
    table = paper_study.RUNS if preset == "tiny" else None
    if table is not None:
        versions = {r["env_version"] for r in results.read_rows(db, table)}
        assert versions == {results.env_version()}
        # The learners came back to the driver, which saved them.
        saved = sorted(p.name for p in (out / "checkpoints").iterdir())
        assert saved == ["tiny-ddqn-5x1-r0.pt", "tiny-ddqn-5x1-r1.pt"]


def killing_the_first_ddqn_worker(marks):
    """``run_task`` that kills its own worker the first time it trains ddqn rep 0.

    Every attempt leaves ``marks/POLICY-TRAIN-REP-PID``; the kill comes after
    the task's work is done and before its result is returned, so a worker
    that had written anything, or a driver that kept a half result, would show.
    """

    def run_task(task):
        name = f"{task.policy}-{task.train}-{task.repetition}"
        (marks / f"{name}-{os.getpid()}").touch()
        result = paper_study.run_task(task)
        killed = marks / "killed"
        if task.policy == "ddqn" and task.repetition == 0 and not killed.exists():
            killed.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return result

    return run_task


def test_a_worker_killed_mid_task_gets_the_task_rerun_once(cluster, tmp_path):
    marks = tmp_path / "attempts"
    marks.mkdir()
    study = dataclasses.replace(
        paper_study.STUDY, run_task=killing_the_first_ddqn_worker(marks)
    )
    out = tmp_path / "out"
    stats = grid.run(
        study, paper_study.PRESETS["tiny"], out, ray_address=cluster, log=io.StringIO()
    )
    assert stats == {
        "tasks": 6,
        "inserted": 12,
        "skipped_duplicates": 0,
        "taken_over": 0,
    }
    killed = int((marks / "killed").read_text())
    attempts = {}
    for mark in marks.glob("*-*-*-*"):
        name, pid = mark.name.rsplit("-", 1)
        attempts.setdefault(name, []).append(int(pid))
    assert sorted(attempts) == sorted(
        f"{p}-{t}-{r}"
        for r in (0, 1)
        for p, t in (("random", "-"), ("goal", "-"), ("ddqn", "5x1"))
    )
    rerun = attempts.pop("ddqn-5x1-0")
    assert len(rerun) == 2 and killed in rerun and len(set(rerun)) == 2
    assert all(len(pids) == 1 for pids in attempts.values()), attempts
    # Every row once, equal to a clean run's; no lease left; learners saved.
    db = out / grid.DB_NAME
    assert hashed("tiny", db) == stored("tiny")
    assert leases_left(db) == 0
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "tiny-ddqn-5x1-r0.pt",
        "tiny-ddqn-5x1-r1.pt",
    ]


def always_dies(task):
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_task_whose_worker_always_dies_stops_the_run_naming_it(cluster):
    ray_exec = executors.RayExecutor(always_dies, cluster, lambda t: t, max_retries=1)
    try:
        ray_exec.submit("the task")
        with pytest.raises(RuntimeError, match=r"failed 2 times.*'the task'") as err:
            while ray_exec.next_result(5.0) is None:
                pass
        assert isinstance(err.value.__cause__, ray.exceptions.RayError)
        assert ray_exec.in_flight == 0
    finally:
        ray_exec.close(abort=True)
    assert ray.is_initialized()  # the module's session, not the executor's
