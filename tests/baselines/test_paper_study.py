"""The single-learner study: its plan, resume with a learner, Ray, checkpoint reuse."""

import dataclasses
import io
import sqlite3

import pytest

from baselines import grid
from baselines.paper_study import PRESETS, RUNS, STUDY, plan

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
    return [tuple(r[k] for k in RUNS.key) for r in grid.read_rows(db, RUNS)]


def run(preset, out, **kw):
    return grid.run(STUDY, preset, out, log=io.StringIO(), **kw)


def test_plan_covers_the_grid_repetition_by_repetition(tmp_path):
    tasks = plan(PRESETS["quick"], set(), tmp_path)
    reps = [t.repetition for t in tasks]
    assert reps == sorted(reps)
    first = tasks[0]
    assert (first.policy, first.train, first.tests[0]) == (
        "ddqn",
        "5x1",
        ("5x1", "local"),
    )
    assert first.checkpoint == str(tmp_path / "checkpoints" / "ddqn-5x1-r0.pt")
    # Extrapolation: a 5x2 learner is not tested on setups with fewer groups.
    five_by_two = next(t for t in tasks if t.train == "5x2")
    assert {test for test, _ in five_by_two.tests} == {"5x2", "10x2", "5x3"}
    planned = {
        (t.preset, t.train, t.repetition, test, s, t.policy)
        for t in tasks
        for test, s in t.tests
    }
    assert planned == expected_keys(PRESETS["quick"])
    assert plan(PRESETS["quick"], planned, tmp_path) == []


@pytest.fixture
def torchrl():
    pytest.importorskip("torch")
    return pytest.importorskip("torchrl")


def test_interrupted_grid_resumes_with_every_run_exactly_once(tmp_path, torchrl):
    db = tmp_path / "r.sqlite"
    want = expected_keys(TINY)
    # A heuristic row already there from an earlier attempt.
    con = grid.connect(db, STUDY.tables)
    sentinel = {
        "preset": "tiny",
        "train_setup": "-",
        "repetition": 1,
        "test_setup": "5x2",
        "sensing": "local",
        "policy": "goal",
        "episodes": 2,
        "success": 2,
        "mean_steps": -1.0,
    }
    assert RUNS.insert(con, sentinel)
    con.close()
    first = run(TINY, tmp_path, db=db, workers=0, max_tasks=2)
    assert first["tasks"] == 2
    partial = keys_in(db)
    assert len(partial) == len(set(partial)) < len(want)
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    assert ckpt.exists()
    mtime = ckpt.stat().st_mtime_ns

    second = run(TINY, tmp_path, db=db, workers=0)
    assert second["skipped_duplicates"] == 0
    final = keys_in(db)
    assert len(final) == len(set(final))
    assert set(final) == want
    # Nothing that was done was redone: the sentinel row and the checkpoint stand.
    row = next(r for r in grid.read_rows(db, RUNS) if r["mean_steps"] == -1.0)
    assert row["policy"] == "goal"
    assert ckpt.stat().st_mtime_ns == mtime
    learner = [r for r in grid.read_rows(db, RUNS) if r["policy"] == "ddqn"]
    assert all(r["train_frames"] == 300 and r["explored_states"] > 0 for r in learner)


def test_a_learner_killed_before_its_tests_is_loaded_not_retrained(tmp_path, torchrl):
    db = tmp_path / "r.sqlite"
    run(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    # Drop one of its rows: as if the process died after saving the learner.
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE test_setup = '5x2' AND policy = 'ddqn'")
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    mtime = ckpt.stat().st_mtime_ns
    stats = run(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    assert stats["inserted"] == 1
    assert ckpt.stat().st_mtime_ns == mtime


def test_a_learner_of_another_preset_is_not_reused(tmp_path, torchrl):
    run(TINY, tmp_path, db=tmp_path / "a.sqlite", workers=0, max_tasks=1)
    longer = dataclasses.replace(TINY, ddqn={**TINY.ddqn, "total_frames": 400})
    with pytest.raises(ValueError, match="total_frames"):
        run(longer, tmp_path, db=tmp_path / "b.sqlite", workers=0, max_tasks=1)


def test_ray_path_writes_rows_and_ships_saved_learners(tmp_path, torchrl, fake_ray):
    db = tmp_path / "r.sqlite"
    run(TINY, tmp_path, db=db, ray_address="auto", max_tasks=1)
    assert fake_ray.address == "auto" and fake_ray.cpus == 1
    # The remote task had no path on our disk: the driver saved what it returned.
    assert fake_ray.shipped[0].checkpoint is None
    ckpt = tmp_path / "checkpoints" / "ddqn-5x1-r0.pt"
    assert ckpt.exists()
    mtime = ckpt.stat().st_mtime_ns
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE policy = 'ddqn'")
    run(TINY, tmp_path, db=db, ray_address="auto")
    # The saved learner went along with its task, and was not retrained.
    relearn = [
        t for t in fake_ray.shipped[1:] if t.policy == "ddqn" and t.repetition == 0
    ]
    assert relearn[0].preloaded is not None
    assert ckpt.stat().st_mtime_ns == mtime
    assert sorted(keys_in(db)) == sorted(expected_keys(TINY))


def test_a_preset_world_reaches_training_and_every_test(tmp_path):
    from baselines.paper_study import run_task

    preset = dataclasses.replace(
        TINY,
        name="tiny-world",
        task="no-goal",
        env={"max_steps": 30},
        heuristics=("follow",),
        repetitions=1,
    )
    tasks = plan(preset, set(), tmp_path)
    world = {"task": "no-goal", "env": {"max_steps": 30}}
    learner = next(t for t in tasks if t.policy == "ddqn")
    assert {k: learner.overrides[k] for k in world} == world
    heuristic = next(t for t in tasks if t.policy == "follow")
    assert heuristic.overrides == world
    result = run_task(dataclasses.replace(heuristic, seeds=(0,) * len(heuristic.tests)))
    # 30-step episodes: every one ends by step 30 (a timeout at the latest).
    assert all(row["mean_steps"] <= 30 for row in result.rows)
    assert PRESETS["tiny"].world() == {}
