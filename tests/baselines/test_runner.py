"""The runner resumes: a partial run, a restart, and every run exactly once."""

import sqlite3

import pytest

pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.runner import (
    KEY,
    PRESETS,
    connect,
    insert_row,
    plan,
    read_rows,
    run_preset,
)

TINY = PRESETS["tiny"]


def expected_keys(preset):
    keys = set()
    for train in preset.train_setups:
        for rep in range(preset.repetitions):
            for t in preset.tests_for(train):
                for s in preset.sensings:
                    keys.add((preset.name, train.name, rep, t.name, s, "ddqn"))
    for h in preset.heuristics:
        for rep in range(preset.repetitions):
            for t in preset.test_setups:
                for s in preset.heuristic_sensings:
                    keys.add((preset.name, "-", rep, t.name, s, h))
    return keys


def keys_in(db):
    return [tuple(r[k] for k in KEY) for r in read_rows(db)]


def test_interrupted_grid_resumes_with_every_run_exactly_once(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    want = expected_keys(TINY)
    # First attempt "killed" after two tasks (the first learner and part of the
    # rest), plus one heuristic row already there from an even earlier attempt.
    con = connect(db)
    sentinel = {
        "preset": "tiny",
        "train_setup": "-",
        "repetition": 1,
        "test_setup": "5x2",
        "sensing": "local",
        "policy": "goal",
        "episodes": 2,
        "success": 2,
        "collision": 0,
        "lost": 0,
        "captured": 0,
        "timeout": 0,
        "mean_steps": -1.0,
    }
    assert insert_row(con, sentinel)
    assert not insert_row(con, sentinel)  # the unique key refuses a duplicate
    con.close()
    first = run_preset(TINY, tmp_path, db=db, workers=0, max_tasks=2)
    assert first["tasks"] == 2
    partial = keys_in(db)
    assert len(partial) == len(set(partial)) < len(want)
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    assert ckpt.exists()
    mtime = ckpt.stat().st_mtime_ns

    second = run_preset(TINY, tmp_path, db=db, workers=0)
    assert second["skipped_duplicates"] == 0
    final = keys_in(db)
    assert len(final) == len(set(final))
    assert set(final) == want
    # Nothing that was done was redone: the sentinel row and the checkpoint stand.
    row = next(r for r in read_rows(db) if r["mean_steps"] == -1.0)
    assert row["policy"] == "goal"
    assert ckpt.stat().st_mtime_ns == mtime

    third = run_preset(TINY, tmp_path, db=db, workers=0)
    assert third == {"tasks": 0, "inserted": 0, "skipped_duplicates": 0}
    assert plan(TINY, set(final), tmp_path) == []


def test_a_learner_killed_before_its_tests_is_loaded_not_retrained(tmp_path):
    db = tmp_path / "r.sqlite"
    run_preset(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    # Drop one of its rows: as if the process died after saving the learner.
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE test_setup = '5x2' AND policy = 'ddqn'")
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    mtime = ckpt.stat().st_mtime_ns
    stats = run_preset(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    assert stats["inserted"] == 1
    assert ckpt.stat().st_mtime_ns == mtime


def test_ray_path_explains_a_missing_install(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(SystemExit, match="pip install"):
        run_preset(TINY, tmp_path, workers=0, ray_address="auto", max_tasks=1)


class Ref:
    """A hashable stand-in for a Ray ObjectRef."""

    def __init__(self, value):
        self.value = value


class FakeRay:
    """Just enough of Ray's API, run synchronously, to drive the --ray path."""

    def __init__(self):
        self.address = None
        self.cpus = None

    def init(self, address=None, ignore_reinit_error=False):
        self.address = address

    def remote(self, num_cpus):
        self.cpus = num_cpus

        def wrap(fn):
            class Remote:
                @staticmethod
                def remote(*args):
                    return Ref(fn(*args))

            return Remote

        return wrap

    def wait(self, refs, num_returns=1):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        return ref.value

    def cancel(self, ref):
        pass


def test_ray_path_writes_rows_and_ships_saved_learners(tmp_path, monkeypatch):
    import sys

    import baselines.ddqn  # noqa: F401 - torchrl probes for ray at import: do it first

    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    db = tmp_path / "r.sqlite"
    run_preset(TINY, tmp_path, db=db, workers=0, ray_address="auto", max_tasks=1)
    assert fake.address == "auto" and fake.cpus == 1
    # The driver, not the worker, saved the learner the remote task returned.
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    assert ckpt.exists()
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE policy = 'ddqn'")
    tasks = plan(TINY, set(), tmp_path)
    from baselines.runner import _preload

    assert _preload(tasks[0]).preloaded is not None
    run_preset(TINY, tmp_path, db=db, workers=0, ray_address="auto")
    final = keys_in(db)
    assert sorted(final) == sorted(expected_keys(TINY))
