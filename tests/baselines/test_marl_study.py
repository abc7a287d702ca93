"""The MARL study: its plan, a resumed run with every row exactly once, the report."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.marl_study import (
    ALGOS,
    KEY,
    MARL_PRESETS,
    MARLPreset,
    eval_seed,
    plan,
    read_rows,
    report,
    run_marl_preset,
)

TINY = MARL_PRESETS["marl-tiny"]


def expected_keys(p):
    keys = set()
    tests = p.all_tests()
    for rep in range(p.repetitions):
        for team in p.teams:
            for algo in p.algos:
                for t, c in p.tests_for(team):
                    keys.add((p.name, algo, team, rep, t, c))
        for t, c in tests:
            ddqn_train = f"{p.ddqn_setup_for(t).name}/k1/random"
            keys.add((p.name, "ddqn", ddqn_train, rep, t, c))
            for name in ("follow", "random", "scripted"):
                keys.add((p.name, name, "-", rep, t, c))
    return keys


def test_preset_validation_names_the_field():
    with pytest.raises(ValueError, match="algos"):
        MARLPreset(
            name="x", teams=("5x2/k2",), algos=("coma",), repetitions=1, episodes=1
        )
    with pytest.raises(ValueError, match="teammates"):
        MARLPreset(
            name="x",
            teams=("5x2/k2",),
            algos=("iql",),
            repetitions=1,
            episodes=1,
            teammates=("humans",),
        )


def test_every_policy_of_a_test_gets_the_same_episodes():
    seeds = {eval_seed(TINY, 0, t, c) for t, c in TINY.all_tests()}
    assert len(seeds) == len(TINY.all_tests())  # different tests: different scenes
    assert eval_seed(TINY, 0, "5x2/k2/one-per-group", "fl-orca") == eval_seed(
        TINY, 0, "5x2/k2/one-per-group", "fl-orca"
    )


def test_interrupted_study_resumes_with_every_row_once(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    first = run_marl_preset(TINY, tmp_path, db=db, workers=0, max_tasks=2)
    assert first["tasks"] == 2
    rows = read_rows(db)
    assert {r["policy"] for r in rows} == {"iql", "qmix"}
    assert (
        tmp_path / "checkpoints" / "marl-tiny-iql-5x2_k2_one-per-group-r0.pt"
    ).exists()
    left = plan(TINY, {tuple(r[k] for k in KEY) for r in rows}, tmp_path)
    assert all(t.policy not in ("iql", "qmix") for t in left)
    second = run_marl_preset(TINY, tmp_path, db=db, workers=0)
    assert second["skipped_duplicates"] == 0
    keys = [tuple(r[k] for k in KEY) for r in read_rows(db)]
    assert len(keys) == len(set(keys))
    assert set(keys) == expected_keys(TINY)
    again = run_marl_preset(TINY, tmp_path, db=db, workers=0)
    assert again["tasks"] == 0
    for r in read_rows(db):
        outcomes = json.loads(r["outcomes"])
        assert len(outcomes) == r["episodes"] == TINY.episodes
        k = len(outcomes[0])
        assert r["learner_episodes"] == k * r["episodes"]
        total = sum(
            r[n] for n in ("success", "collision", "lost", "captured", "timeout")
        )
        assert total == r["learner_episodes"]
        assert r["success"] == sum(code == 1 for ep in outcomes for code in ep)
    # The policies of one test saw the same scenes.
    seeds = {
        (r["test_team"], r["teammates"], r["repetition"]): set() for r in read_rows(db)
    }
    for r in read_rows(db):
        seeds[(r["test_team"], r["teammates"], r["repetition"])].add(r["eval_seed"])
    assert all(len(s) == 1 for s in seeds.values())
    text = report(db, tmp_path, preset="marl-tiny")
    assert "5x2/k2/one-per-group" in text and "scripted" in text
    assert (tmp_path / "marl-results.md").read_text() == text
    assert (tmp_path / "marl-success.png").stat().st_size > 1000
    assert set(ALGOS) >= set(TINY.algos)


def test_ray_path_returns_learners_to_the_driver(tmp_path, monkeypatch):
    import sys

    import baselines.marl_value  # noqa: F401 - torchrl probes for ray at import
    from tests.baselines.test_runner import FakeRay

    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    db = tmp_path / "s.sqlite"
    run_marl_preset(TINY, tmp_path, db=db, workers=0, ray_address="auto", max_tasks=1)
    assert fake.address == "auto" and fake.cpus == 1
    # The remote task had no checkpoint path: the driver saved what it returned.
    assert (
        tmp_path / "checkpoints" / "marl-tiny-iql-5x2_k2_one-per-group-r0.pt"
    ).exists()
    assert {r["policy"] for r in read_rows(db)} == {"iql"}


def test_a_checkpoint_trained_otherwise_is_not_reused(tmp_path):
    import dataclasses

    run_marl_preset(TINY, tmp_path, db=tmp_path / "a.sqlite", workers=0, max_tasks=1)
    other = dataclasses.replace(TINY, value={**TINY.value, "total_frames": 200})
    with pytest.raises(ValueError, match="total_frames"):
        run_marl_preset(
            other, tmp_path, db=tmp_path / "b.sqlite", workers=0, max_tasks=1
        )
