"""The single-learner study: its plan, resume with a learner, Ray, checkpoint reuse."""

import dataclasses
import io
import sqlite3

import pytest

from baselines.engine import grid, results
from baselines.studies.paper.study import PRESETS, RUNS, STUDY, plan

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
    return [tuple(r[k] for k in RUNS.key) for r in results.read_rows(db, RUNS)]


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
    assert first.checkpoint == str(tmp_path / "checkpoints" / "quick-ddqn-5x1-r0.pt")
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
    # A (valid) heuristic row already there from an earlier attempt.
    con = results.connect(db, STUDY.tables)
    sentinel = {
        "preset": "tiny",
        "train_setup": "-",
        "repetition": 1,
        "test_setup": "5x2",
        "sensing": "local",
        "policy": "goal",
        "episodes": 2,
        **dict.fromkeys(("collision", "lost", "captured", "timeout"), 0),
        "success": 2,
        "mean_steps": 999.0,
        "mean_return": 1.0,
        "mean_segregated": 1.0,
        "eval_seed": 0,
        "outcomes": "[1, 1]",
    }
    assert RUNS.insert(con, sentinel)
    con.close()
    first = run(TINY, tmp_path, db=db, workers=0, max_tasks=2)
    assert first["tasks"] == 2
    partial = keys_in(db)
    assert len(partial) == len(set(partial)) < len(want)
    ckpt = tmp_path / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    assert ckpt.exists()
    mtime = ckpt.stat().st_mtime_ns

    second = run(TINY, tmp_path, db=db, workers=0)
    assert second["skipped_duplicates"] == 0
    final = keys_in(db)
    assert len(final) == len(set(final))
    assert set(final) == want
    # Nothing that was done was redone: the sentinel row and the checkpoint stand.
    row = next(r for r in results.read_rows(db, RUNS) if r["mean_steps"] == 999.0)
    assert row["policy"] == "goal"
    assert ckpt.stat().st_mtime_ns == mtime
    learner = [r for r in results.read_rows(db, RUNS) if r["policy"] == "ddqn"]
    assert all(r["train_frames"] == 300 and r["explored_states"] > 0 for r in learner)


def test_a_learner_killed_before_its_tests_is_loaded_not_retrained(tmp_path, torchrl):
    db = tmp_path / "r.sqlite"
    run(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    # Drop one of its rows: as if the process died after saving the learner.
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE test_setup = '5x2' AND policy = 'ddqn'")
    ckpt = tmp_path / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    mtime = ckpt.stat().st_mtime_ns
    stats = run(TINY, tmp_path, db=db, workers=0, max_tasks=1)
    assert stats["inserted"] == 1
    assert ckpt.stat().st_mtime_ns == mtime


TIMING = {"created", "env_version", "train_seconds", "train_fps", "eval_seconds"}


def behaviour(db):
    """The rows without the columns that measure the machine, in key order."""
    rows = [{k: v for k, v in r.items() if k not in TIMING} for r in rows_of(db)]
    return sorted(rows, key=lambda r: tuple(r[k] for k in RUNS.key))


def rows_of(db):
    return results.read_rows(db, RUNS)


def test_a_learner_trained_otherwise_is_retrained_not_reused(tmp_path, torchrl):
    ckpt = tmp_path / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    run(TINY, tmp_path, db=tmp_path / "a.sqlite", workers=0, max_tasks=1)
    saved = torch_load(ckpt)["provenance"]
    assert (saved["preset"], saved["train"], saved["repetition"]) == ("tiny", "5x1", 0)
    # The same preset, changed: its learner is trained again, over the old one.
    longer = dataclasses.replace(
        TINY, settings={"ddqn": {**TINY.overrides(), "total_frames": 400}}
    )
    with pytest.warns(results.GridWarning, match=r"config\.fields\.total_frames"):
        run(longer, tmp_path, db=tmp_path / "b.sqlite", workers=0, max_tasks=1)
    assert torch_load(ckpt)["provenance"]["config"]["fields"]["total_frames"] == 400
    fresh = tmp_path / "fresh"
    run(longer, fresh, db=fresh / "c.sqlite", workers=0, max_tasks=1)
    assert behaviour(tmp_path / "b.sqlite") == behaviour(fresh / "c.sqlite")
    assert {r["train_frames"] for r in rows_of(tmp_path / "b.sqlite")} == {400}
    # Asked to refuse, the runner names the file and the fields instead.
    with pytest.raises(ValueError, match=r"tiny-ddqn-5x1-r0\.pt.*total_frames"):
        run(
            TINY,
            tmp_path,
            db=tmp_path / "d.sqlite",
            workers=0,
            max_tasks=1,
            on_mismatch="refuse",
        )


def torch_load(path):
    import torch

    return torch.load(path, weights_only=True)


def foreign_torch_file(path):
    import torch

    torch.save({"state_dict": {"0.weight": torch.zeros(9, 16)}, "epoch": 3}, path)


def truncated(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def another_repetitions_learner(path):
    other = path.with_name("tiny-ddqn-5x1-r1.pt")
    path.write_bytes(other.read_bytes())


@pytest.mark.parametrize(
    ("spoil", "warning"),
    [
        (another_repetitions_learner, r"repetition \(saved 1, wanted 0\)"),
        (foreign_torch_file, "is not a segswarm checkpoint"),
        (truncated, "is corrupt or truncated"),
    ],
)
def test_a_foreign_or_broken_checkpoint_is_retrained(tmp_path, torchrl, spoil, warning):
    db = tmp_path / "r.sqlite"
    run(TINY, tmp_path, db=db, workers=0)
    want = behaviour(db)
    ckpt = tmp_path / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    spoil(ckpt)
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM runs WHERE policy = 'ddqn' AND repetition = 0")
    with pytest.warns(results.GridWarning, match=warning) as caught:
        run(TINY, tmp_path, db=db, workers=0)
    assert str(ckpt) in str(caught[0].message)
    assert behaviour(db) == want  # retrained: the same learner, the same rows
    assert torch_load(ckpt)["provenance"]["repetition"] == 0


def test_ray_path_writes_rows_and_ships_saved_learners(tmp_path, torchrl, fake_ray):
    db = tmp_path / "r.sqlite"
    run(TINY, tmp_path, db=db, ray_address="auto", max_tasks=1)
    assert fake_ray.address == "auto" and fake_ray.cpus == 1
    # The remote task had no path on our disk: the driver saved what it returned.
    assert fake_ray.shipped[0].checkpoint is None
    ckpt = tmp_path / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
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
    from baselines.studies.paper.study import run_task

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
