"""The experiment engine: table, resume after a kill, seeds, executors, checkpoints.

The grid here is the single-learner study with heuristics only (no torch, a
second per task), so every executor runs the real task function.
"""

from __future__ import annotations

import dataclasses
import io
import os
import re
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from baselines.common import Setup
from baselines.engine import executors, grid, leases, results
from baselines.studies.paper import study as paper_study

TOY = paper_study.Preset(
    name="toy",
    train_setups=(),
    test_setups=(Setup(5, 1), Setup(5, 2)),
    repetitions=3,
    episodes=1,
    heuristics=("random", "goal"),
    heuristic_sensings=("local", "global"),
)
STUDY = paper_study.STUDY
KEY = paper_study.RUNS.key
TIMING = {"created", "eval_seconds", "train_seconds", "train_fps", "env_version"}
SMALL = results.Table(
    "things",
    (("preset", "TEXT"), ("name", "TEXT"), ("value", "REAL")),
    ("preset", "name"),
)


def expected_keys(preset):
    return {
        (preset.name, "-", rep, t.name, s, h)
        for rep in range(preset.repetitions)
        for h in preset.heuristics
        for t in preset.test_setups
        for s in preset.heuristic_sensings
    }


def keys_in(db):
    return [tuple(r[k] for k in KEY) for r in results.read_rows(db, paper_study.RUNS)]


def behaviour(db):
    """The rows without the columns that measure the machine, in key order."""
    rows = results.read_rows(db, paper_study.RUNS)
    return sorted(
        ({k: v for k, v in r.items() if k not in TIMING} for r in rows),
        key=lambda r: tuple(r[k] for k in KEY),
    )


class KillAfter(io.StringIO):
    """A progress log that raises KeyboardInterrupt (Ctrl-C, SIGTERM) at task K."""

    def __init__(self, tasks):
        super().__init__()
        self.left = tasks + 1  # the header line comes first

    def write(self, text):
        if text.strip():
            self.left -= 1
            if self.left == 0:
                raise KeyboardInterrupt("killed")
        return super().write(text)


def test_table_refuses_duplicates_and_reads_per_preset(tmp_path):
    db = tmp_path / "t.sqlite"
    con = results.connect(db, [SMALL])
    assert SMALL.insert(con, {"preset": "a", "name": "x", "value": 1.0})
    assert not SMALL.insert(con, {"preset": "a", "name": "x", "value": 2.0})
    assert SMALL.insert(con, {"preset": "b", "name": "x", "value": 3.0})
    assert SMALL.done_keys(con, "a") == {("a", "x")}
    con.close()
    assert [r["value"] for r in results.read_rows(db, SMALL, "a")] == [1.0]
    assert len(results.read_rows(db, SMALL)) == 2


def test_an_older_database_gains_new_columns_and_keeps_its_rows(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as con:
        con.execute(
            "CREATE TABLE things (preset TEXT, name TEXT, UNIQUE (preset, name))"
        )
        con.execute("INSERT INTO things VALUES ('a', 'x')")
    results.connect(db, [SMALL]).close()
    rows = results.read_rows(db, SMALL)
    assert rows == [{"preset": "a", "name": "x", "value": None}]


def test_reading_never_writes(tmp_path):
    missing = tmp_path / "nothing.sqlite"
    assert results.read_rows(missing, SMALL) == []
    assert not missing.exists()
    db = tmp_path / "other.sqlite"
    results.connect(db, [paper_study.RUNS]).close()
    before = db.read_bytes()
    assert results.read_rows(db, SMALL) == []  # no such table: no rows, none made
    assert db.read_bytes() == before


def test_eval_seeds_are_common_to_policies_and_differ_between_tests():
    a = grid.eval_seed("eval", 0, 1, "5x2", "local")
    assert a == grid.eval_seed("eval", 0, 1, "5x2", "local") == 1972940499 % 10**9
    others = {
        grid.eval_seed("eval", 0, 2, "5x2", "local"),
        grid.eval_seed("eval", 0, 1, "5x1", "local"),
        grid.eval_seed("eval", 0, 1, "5x2", "global"),
        grid.eval_seed("marl-eval", 0, 1, "5x2", "local"),
        grid.eval_seed("eval", 1, 1, "5x2", "local"),
    }
    assert a not in others and len(others) == 5


def test_killed_run_resumes_with_every_key_exactly_once(tmp_path):
    db = tmp_path / "r.sqlite"
    with pytest.raises(KeyboardInterrupt):
        grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=KillAfter(2))
    partial = keys_in(db)
    # The killed task's rows were committed before its progress line.
    assert len(partial) == len(set(partial)) == 2 * 4
    second = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    assert second["tasks"] == 3 * 2 - 2
    assert second["skipped_duplicates"] == 0
    final = keys_in(db)
    assert len(final) == len(set(final))
    assert set(final) == expected_keys(TOY)
    again = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    assert again == {
        "tasks": 0,
        "inserted": 0,
        "skipped_duplicates": 0,
        "taken_over": 0,
    }
    assert leases_in(db) == []  # every lease released


def test_pool_and_inline_executors_write_identical_rows(tmp_path):
    log = io.StringIO()
    grid.run(STUDY, TOY, tmp_path, db=tmp_path / "inline.sqlite", workers=0, log=log)
    lines = log.getvalue().splitlines()
    assert [ln.split(" tasks")[0] for ln in lines if ln.endswith(" runs")] == [
        f"[{TOY.name}] {i}/6" for i in range(1, 7)
    ]
    # A pool killed after its first result: the rest is finished by a new pool.
    with pytest.raises(KeyboardInterrupt):
        grid.run(
            STUDY,
            TOY,
            tmp_path,
            db=tmp_path / "pool.sqlite",
            workers=2,
            log=KillAfter(1),
        )
    assert 0 < len(keys_in(tmp_path / "pool.sqlite")) < len(expected_keys(TOY))
    grid.run(
        STUDY, TOY, tmp_path, db=tmp_path / "pool.sqlite", workers=2, log=io.StringIO()
    )
    inline, pooled = (
        behaviour(tmp_path / "inline.sqlite"),
        behaviour(tmp_path / "pool.sqlite"),
    )
    assert len(inline) == len(expected_keys(TOY))
    assert pooled == inline


def test_every_policy_of_a_test_gets_the_same_first_seed(tmp_path):
    grid.run(STUDY, TOY, tmp_path, workers=0, log=io.StringIO())
    seeds: dict[tuple, set] = {}
    for r in results.read_rows(tmp_path / grid.DB_NAME, paper_study.RUNS):
        test = (r["repetition"], r["test_setup"], r["sensing"])
        seeds.setdefault(test, set()).add(r["eval_seed"])
        assert r["eval_seed"] == grid.eval_seed("eval", TOY.seed, *test)
    assert all(len(s) == 1 for s in seeds.values())
    assert len(seeds) == 3 * 2 * 2


def test_ray_executor_runs_every_task_remotely(tmp_path, fake_ray):
    db = tmp_path / "ray.sqlite"
    grid.run(STUDY, TOY, tmp_path, db=db, ray_address="auto", log=io.StringIO())
    assert fake_ray.address == "auto" and fake_ray.cpus == 1
    assert fake_ray.retries == executors.RAY_MAX_RETRIES
    assert len(fake_ray.shipped) == 6
    assert set(keys_in(db)) == expected_keys(TOY)
    # The driver's own code goes with the job; the session it started is stopped.
    shipped = sorted(Path(d).name for d in fake_ray.runtime_env["py_modules"])
    assert shipped == ["baselines", "segswarm"]
    assert not fake_ray.running


def test_ray_path_uses_a_session_it_did_not_start_and_leaves_it(tmp_path, fake_ray):
    fake_ray.init(address="10.0.0.1:6379", runtime_env=None)
    grid.run(STUDY, TOY, tmp_path, ray_address="auto", log=io.StringIO())
    assert fake_ray.address == "10.0.0.1:6379" and fake_ray.running
    assert len(fake_ray.shipped) == 6


def test_ray_path_explains_a_missing_install(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(SystemExit, match="pip install"):
        grid.run(STUDY, TOY, tmp_path, ray_address="auto", log=io.StringIO())


# -- learners: trained once, then loaded, never reused when they do not match --


SPOILS = {
    "success > episodes": "UPDATE runs SET success = episodes + 1",
    "a NULL": "UPDATE runs SET mean_steps = NULL",
    "counts not summing": "UPDATE runs SET lost = lost + 1",
    "a negative value": "UPDATE runs SET mean_steps = -1",
    "malformed outcomes": "UPDATE runs SET outcomes = '[1, 3'",
    "outcomes of another row": "UPDATE runs SET outcomes = '[5]'",
    "text in a count": "UPDATE runs SET collision = 'none'",
}


@pytest.mark.parametrize("spoil", sorted(SPOILS))
def test_an_invalid_row_is_redone_and_replaced_with_a_warning(tmp_path, spoil):
    db = tmp_path / "r.sqlite"
    grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    want = behaviour(db)
    where = "WHERE policy = 'goal' AND repetition = 1 AND test_setup = '5x2'"
    with sqlite3.connect(db) as con:
        con.execute(f"{SPOILS[spoil]} {where} AND sensing = 'global'")
    key = ("toy", "-", 1, "5x2", "global", "goal")
    with pytest.warns(results.GridWarning, match=re.escape(f"row {key} of runs")):
        stats = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    # Only its task ran again, for that row alone, which it replaced.
    assert (stats["tasks"], stats["inserted"], stats["skipped_duplicates"]) == (1, 1, 0)
    assert behaviour(db) == want
    assert keys_in(db).count(key) == 1


def test_reports_leave_invalid_rows_out_and_say_so(tmp_path):
    pytest.importorskip("matplotlib")
    from baselines.studies.paper import report as analysis

    db = tmp_path / "r.sqlite"
    grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    with sqlite3.connect(db) as con:
        con.execute("UPDATE runs SET success = 99 WHERE policy = 'goal'")
        con.execute("UPDATE runs SET outcomes = 'garbage' WHERE policy = 'random'")
    text = analysis.report(db, tmp_path / "out", preset="toy")
    assert "24 invalid row(s) of runs left out" in text
    assert "success 99 > 1 episodes" in text and "outcomes is not JSON" in text
    with sqlite3.connect(db) as con:
        con.execute("UPDATE runs SET episodes = NULL WHERE policy = 'random'")
    assert "no valid results" in analysis.report(db, tmp_path / "out", preset="toy")


# -- leases: two runners on one database ------------------------------------------


def leases_in(db):
    with sqlite3.connect(db) as con:
        return con.execute("SELECT task, owner FROM leases").fetchall()


def put_lease(db, task, host, pid, expires_in):
    with sqlite3.connect(db) as con:
        con.execute(leases.SCHEMA)
        con.execute(
            "INSERT INTO leases VALUES (?, ?, ?, ?, NULL, ?, ?)",
            (task, f"{host}:{pid}", host, pid, time.time(), time.time() + expires_in),
        )


def dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


HOST = socket.gethostname()
FIRST = "runs|toy|random|-|0"  # the key of TOY's first task


@pytest.mark.parametrize(
    ("host", "pid", "expires_in", "taken"),
    [
        ("elsewhere", 1, 3600, False),  # another host, unexpired: it holds
        ("elsewhere", 1, -1, True),  # expired: its owner stopped renewing
        (HOST, "dead", 3600, True),  # our host, its process gone: at once
        (HOST, "self", 3600, False),  # a live process of ours (another run)
    ],
)
def test_a_lease_holds_while_its_owner_lives(tmp_path, host, pid, expires_in, taken):
    db = tmp_path / "r.sqlite"
    pid = {"dead": dead_pid(), "self": os.getpid()}.get(pid, pid)
    put_lease(db, FIRST, host, pid, expires_in)
    log = io.StringIO()
    # Five tasks are free: a runner held off the sixth stops after them.
    n = 6 if taken else 5
    stats = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=log, max_tasks=n)
    done = set(keys_in(db))
    first = {k for k in expected_keys(TOY) if k[5] == "random" and k[2] == 0}
    assert (first <= done) == taken
    assert stats["taken_over"] == int(taken)
    assert stats["tasks"] == n
    if not taken:
        assert leases_in(db) == [(FIRST, f"{host}:{pid}")]  # not ours to drop


def test_a_runner_waits_for_a_task_leased_elsewhere_then_takes_it_over(tmp_path):
    db = tmp_path / "r.sqlite"
    put_lease(db, FIRST, "elsewhere", 1, 3600)
    log = io.StringIO()

    def owner_dies_once_waited_for():
        deadline = time.monotonic() + 60
        while "waiting for 1 task(s)" not in log.getvalue():
            assert time.monotonic() < deadline
            time.sleep(0.05)
        with sqlite3.connect(db) as con:  # it stops renewing: its lease runs out
            con.execute("UPDATE leases SET expires = 0")

    owner = threading.Thread(target=owner_dies_once_waited_for, daemon=True)
    owner.start()
    stats = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=log, lease_seconds=2)
    owner.join()
    assert set(keys_in(db)) == expected_keys(TOY)
    assert (stats["tasks"], stats["taken_over"]) == (6, 1)
    assert leases_in(db) == []


def test_an_invalid_row_replaced_by_another_runner_is_not_redone(tmp_path):
    db = tmp_path / "r.sqlite"
    grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    want = behaviour(db)
    with sqlite3.connect(db) as con:
        con.row_factory = sqlite3.Row
        last = dict(con.execute("SELECT * FROM runs ORDER BY rowid DESC").fetchone())
        con.execute(
            "UPDATE runs SET success = 99 WHERE rowid = (SELECT MAX(rowid) FROM runs)"
        )
    task = f"runs|toy|{last['policy']}|-|{last['repetition']}"
    put_lease(db, task, "elsewhere", 1, 3600)  # another runner redoes it
    log = io.StringIO()

    def the_other_runner_replaces_it():
        deadline = time.monotonic() + 60
        while "waiting for 1 task(s)" not in log.getvalue():
            assert time.monotonic() < deadline
            time.sleep(0.05)
        with sqlite3.connect(db) as con:  # the new row may take the old rowid
            con.execute("DELETE FROM runs WHERE rowid = (SELECT MAX(rowid) FROM runs)")
            names = ", ".join(last)
            marks = ", ".join("?" for _ in last)
            con.execute(
                f"INSERT INTO runs ({names}) VALUES ({marks})", list(last.values())
            )
            con.execute("DELETE FROM leases")

    other = threading.Thread(target=the_other_runner_replaces_it, daemon=True)
    other.start()
    with pytest.warns(results.GridWarning, match="success 99"):
        stats = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=log)
    other.join()
    assert stats["tasks"] == 0
    assert behaviour(db) == want


def test_a_lease_is_renewed_while_its_task_runs(tmp_path):
    db = tmp_path / "r.sqlite"
    con = results.connect(db, [])
    leases.create(con)
    owner = leases.Owner.me()
    with results.transaction(con):
        leases.claim(con, "t", owner, ttl=0.4)
    first = con.execute("SELECT expires FROM leases").fetchone()[0]
    with leases.Heartbeat(db, owner, ttl=0.4):
        time.sleep(0.5)  # past the first expiry: only renewals keep it
        renewed = con.execute("SELECT expires FROM leases").fetchone()[0]
        held = leases.read(con, "t")["t"]
        assert renewed > first and held.live(time.time())
    assert leases.release(con, "t", owner) and not leases.release(con, "t", owner)
    con.close()


# -- files: temporaries of killed writes, foreign databases ------------------------


@pytest.mark.parametrize("store", [".", "store"])  # the database in OUT, or not
def test_temporaries_of_dead_writers_are_removed_at_start(tmp_path, store):
    from segswarm.files import host_tag

    db = tmp_path / store / "r.sqlite"
    ckpts = db.parent / "checkpoints"  # where the learners are written
    ckpts.mkdir(parents=True)
    tag = host_tag()
    dead = ckpts / f"tiny-ddqn-5x1-r0.pt.{tag}-{dead_pid()}-abcd_123.tmp"
    live = ckpts / f"tiny-ddqn-5x1-r1.pt.{tag}-{os.getpid()}-abcd_123.tmp"
    remote = tmp_path / f"results.md.0badf00d-{dead_pid()}-abcd_123.tmp"
    other = tmp_path / "notes.tmp"
    for path in (dead, live, remote, other):
        path.write_text("half")
    log = io.StringIO()
    grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=log)
    assert not dead.exists() and f"removed {dead}" in log.getvalue()
    # A write in progress, another host's and a file not ours stay.
    assert live.exists() and remote.exists() and other.exists()


def test_a_run_names_the_learners_an_older_run_left_under_out(tmp_path):
    out, db = tmp_path / "out", tmp_path / "store" / "r.sqlite"
    old, learners = out / "checkpoints", db.parent / "checkpoints"
    old.mkdir(parents=True)
    learners.mkdir(parents=True)
    learning = dataclasses.replace(TOY, train_setups=(Setup(5, 1),))
    for name in (
        "toy-ddqn-5x1-r0.pt",
        "toy-ddqn-5x1-r1.pt",
        "other-ddqn-5x1-r0.pt",  # another preset's
        "toy-maps-ddqn-5x1-r0.pt",  # a preset whose name begins with this one's
        "toy-ddqn-5x1-r7.pt",  # not a repetition of this preset
    ):
        (old / name).write_bytes(b"kept by an older runner")
    (learners / "toy-ddqn-5x1-r1.pt").write_bytes(b"copied already")
    log = io.StringIO()
    # max_tasks=0: plan (and say), train nothing
    grid.run(STUDY, learning, out, db=db, workers=0, log=log, max_tasks=0)
    said = [line for line in log.getvalue().splitlines() if "learner(s) in" in line]
    # only this preset's learners, only the one not copied
    assert said == [
        f"[toy] 1 learner(s) in {old} are not in {learners}, beside the database, "
        "where this run keeps and looks for them (e.g. toy-ddqn-5x1-r0.pt): copy "
        "them there, or any whose rows are not all written is trained again"
    ]
    # the database in OUT: nothing to say
    log = io.StringIO()
    grid.run(STUDY, learning, out, db=out / "r.sqlite", workers=0, log=log, max_tasks=0)
    assert "learner(s) in" not in log.getvalue()


def test_a_garbage_database_is_named_not_a_results_database(tmp_path):
    db = tmp_path / "junk.sqlite"
    db.write_bytes(b"this is no database" * 100)
    msg = f"{db} is not a segswarm results database"
    with pytest.raises(results.NotAResultsDatabase, match=re.escape(msg)):
        grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    with pytest.raises(ValueError, match=re.escape(msg)):
        results.read_rows(db, paper_study.RUNS)
    other = tmp_path / "app.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE users (name TEXT)")
    with pytest.raises(results.NotAResultsDatabase, match=r"app\.sqlite.*\['users'\]"):
        results.connect(other, STUDY.tables)


@pytest.mark.parametrize(
    ("option", "message"),
    [({"on_mismatch": "ignore"}, "on_mismatch"), ({"lease_seconds": 0}, "lease")],
)
def test_run_refuses_bad_options_before_touching_anything(tmp_path, option, message):
    with pytest.raises(ValueError, match=message):
        grid.run(STUDY, TOY, tmp_path, log=io.StringIO(), **option)
    assert list(tmp_path.iterdir()) == []


def test_only_runs_the_matching_tasks_and_leaves_the_rest_to_do(tmp_path):
    db = tmp_path / "r.sqlite"
    stats = grid.run(
        STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO(), only=["goal"]
    )
    want = {k for k in expected_keys(TOY) if k[5] == "goal"}
    assert set(keys_in(db)) == want
    assert stats["tasks"] == TOY.repetitions  # one task per (policy, repetition)
    # a later runner without the filter does the rest, and only the rest
    stats = grid.run(STUDY, TOY, tmp_path, db=db, workers=0, log=io.StringIO())
    assert set(keys_in(db)) == expected_keys(TOY)
    assert stats["tasks"] == TOY.repetitions
    # a pattern that matches nothing runs nothing, and says so
    other = tmp_path / "o.sqlite"
    log = io.StringIO()
    grid.run(STUDY, TOY, tmp_path, db=other, workers=0, log=log, only="nope*")
    assert "--only 'nope*' matches no task of the preset" in log.getvalue()
    assert "goal" in log.getvalue().split("matches no task")[1]  # names what there is
    stats = grid.run(
        STUDY, TOY, tmp_path, db=other, workers=0, log=io.StringIO(), only=["nope*"]
    )
    assert stats["tasks"] == 0 and keys_in(other) == []
