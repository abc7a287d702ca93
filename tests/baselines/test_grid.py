"""The experiment engine: table, resume after a kill, seeds, executors, checkpoints.

The grid here is the single-learner study with heuristics only (no torch, a
second per task), so every executor runs the real task function.
"""

from __future__ import annotations

import io
import sqlite3

import pytest

from baselines import grid, paper_study
from baselines.common import Setup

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
SMALL = grid.Table(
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
    return [tuple(r[k] for k in KEY) for r in grid.read_rows(db, paper_study.RUNS)]


def behaviour(db):
    """The rows without the columns that measure the machine, in key order."""
    rows = grid.read_rows(db, paper_study.RUNS)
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
    con = grid.connect(db, [SMALL])
    assert SMALL.insert(con, {"preset": "a", "name": "x", "value": 1.0})
    assert not SMALL.insert(con, {"preset": "a", "name": "x", "value": 2.0})
    assert SMALL.insert(con, {"preset": "b", "name": "x", "value": 3.0})
    assert SMALL.done_keys(con, "a") == {("a", "x")}
    con.close()
    assert [r["value"] for r in grid.read_rows(db, SMALL, "a")] == [1.0]
    assert len(grid.read_rows(db, SMALL)) == 2


def test_an_older_database_gains_new_columns_and_keeps_its_rows(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as con:
        con.execute(
            "CREATE TABLE things (preset TEXT, name TEXT, UNIQUE (preset, name))"
        )
        con.execute("INSERT INTO things VALUES ('a', 'x')")
    grid.connect(db, [SMALL]).close()
    rows = grid.read_rows(db, SMALL)
    assert rows == [{"preset": "a", "name": "x", "value": None}]


def test_reading_never_writes(tmp_path):
    missing = tmp_path / "nothing.sqlite"
    assert grid.read_rows(missing, SMALL) == []
    assert not missing.exists()
    db = tmp_path / "other.sqlite"
    grid.connect(db, [paper_study.RUNS]).close()
    before = db.read_bytes()
    assert grid.read_rows(db, SMALL) == []  # no such table: no rows, none made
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
    assert again == {"tasks": 0, "inserted": 0, "skipped_duplicates": 0}


def test_pool_and_inline_executors_write_identical_rows(tmp_path):
    log = io.StringIO()
    grid.run(STUDY, TOY, tmp_path, db=tmp_path / "inline.sqlite", workers=0, log=log)
    assert log.getvalue().count("runs (") == 6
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
    for r in grid.read_rows(tmp_path / grid.DB_NAME, paper_study.RUNS):
        test = (r["repetition"], r["test_setup"], r["sensing"])
        seeds.setdefault(test, set()).add(r["eval_seed"])
        assert r["eval_seed"] == grid.eval_seed("eval", TOY.seed, *test)
    assert all(len(s) == 1 for s in seeds.values())
    assert len(seeds) == 3 * 2 * 2


def test_ray_executor_runs_every_task_remotely(tmp_path, fake_ray):
    db = tmp_path / "ray.sqlite"
    grid.run(STUDY, TOY, tmp_path, db=db, ray_address="auto", log=io.StringIO())
    assert fake_ray.address == "auto" and fake_ray.cpus == 1
    assert len(fake_ray.shipped) == 6
    assert set(keys_in(db)) == expected_keys(TOY)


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


# -- learners: trained once, then loaded --------------------------------------


def learner_task(tmp_path, **kw):
    return grid.Task(
        preset="p", policy="algo", train="5x1", repetition=0, tests=(), episodes=1,
        seed=3, **kw,
    )  # fmt: skip


def fake_training(calls, **config):
    import torch

    def train():
        calls.append(1)
        return {"config": {"seed": 3, **config}, "w": torch.zeros(2)}

    return train


def test_a_learner_is_trained_once_saved_then_loaded(tmp_path):
    pytest.importorskip("torch")
    path = tmp_path / "ckpt" / "a.pt"
    task = learner_task(tmp_path, checkpoint=str(path))
    calls: list[int] = []
    ckpt, for_driver = grid.learner_checkpoint(
        task, fake_training(calls, lr=0.1), {"seed": 3, "lr": 0.1}
    )
    assert calls == [1] and not for_driver and path.exists()
    again, for_driver = grid.learner_checkpoint(
        task, fake_training(calls, lr=0.1), {"seed": 3, "lr": 0.1}
    )
    assert calls == [1] and not for_driver
    assert again["config"] == ckpt["config"]


def test_a_learner_trained_otherwise_is_refused(tmp_path):
    pytest.importorskip("torch")
    path = tmp_path / "a.pt"
    calls: list[int] = []
    task = learner_task(tmp_path, checkpoint=str(path))
    grid.learner_checkpoint(task, fake_training(calls, lr=0.1), {"lr": 0.1})
    with pytest.raises(ValueError, match="lr"):
        grid.learner_checkpoint(task, fake_training(calls, lr=0.2), {"lr": 0.2})
    assert calls == [1]


def test_a_worker_without_our_disk_sends_its_learner_back(tmp_path):
    pytest.importorskip("torch")
    calls: list[int] = []
    ckpt, for_driver = grid.learner_checkpoint(
        learner_task(tmp_path), fake_training(calls), {}
    )
    assert for_driver and calls == [1]
    shipped = learner_task(tmp_path, preloaded=ckpt)
    same, for_driver = grid.learner_checkpoint(shipped, fake_training(calls), {})
    assert same is ckpt and not for_driver and calls == [1]
