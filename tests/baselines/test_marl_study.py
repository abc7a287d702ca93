"""The MARL study: its presets, its plan, a resumed run with every row once, Ray."""

from __future__ import annotations

import dataclasses
import io
import json

import pytest

pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.engine import grid, results
from baselines.scoring.outcomes import OUTCOME_COLUMNS
from baselines.studies.marl.presets import ALGOS, MARL_PRESETS, MARLPreset
from baselines.studies.marl.study import MARL_RUNS, STUDY, plan
from segswarm.sim.outcomes import Outcome

TINY = MARL_PRESETS["marl-tiny"]
CKPT = "marl-tiny-iql-5x2_k2_one-per-group-r0.pt"


def expected_keys(p):
    keys = set()
    tests = p.all_tests()
    for rep in range(p.repetitions):
        for team in p.teams:
            for algo in p.algos:
                for t, c in p.tests_for(team):
                    keys.add((p.name, algo, team, rep, t, c))
        for t, c in tests:
            ddqn_train = f"{p.single_setup_for(t).name}/k1/random"
            keys.add((p.name, "ddqn", ddqn_train, rep, t, c))
            for name in ("follow", "random", "scripted"):
                keys.add((p.name, name, "-", rep, t, c))
    return keys


def rows(db):
    return results.read_rows(db, MARL_RUNS)


def run(preset, out, **kw):
    return grid.run(STUDY, preset, out, log=io.StringIO(), **kw)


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


def test_the_single_learner_trains_on_the_setup_a_test_team_extends():
    marl = MARL_PRESETS["marl"]
    assert marl.single_setup_for("5x2/k1/random").name == "5x2"
    assert marl.single_setup_for("10x2/k2/one-per-group").name == "5x2"
    assert marl.single_setup_for("5x3/k3/one-per-group").name == "5x3"


def test_plan_trains_each_algorithm_once_per_team_and_repetition(tmp_path):
    tasks = plan(TINY, set(), tmp_path)
    trained = [t for t in tasks if t.policy in ALGOS]
    assert [t.policy for t in trained] == list(TINY.algos)
    assert trained[0].tests == (
        ("5x2/k2/one-per-group", "fl-orca"),
        ("5x2/k2/one-per-group", "goal-orca"),
        ("5x2/k1/random", "fl-orca"),
    )
    assert trained[0].checkpoint == str(tmp_path / "checkpoints" / CKPT)
    assert len({t.ident for t in tasks}) == len(tasks)
    planned = {
        (t.preset, t.policy, t.train, t.repetition, *test)
        for t in tasks
        for test in t.tests
    }
    assert planned == expected_keys(TINY)


def test_interrupted_study_resumes_with_every_row_once(tmp_path):
    db = tmp_path / "s.sqlite"
    first = run(TINY, tmp_path, db=db, workers=0, max_tasks=2)
    assert first["tasks"] == 2
    assert {r["policy"] for r in rows(db)} == {"iql", "qmix"}
    assert (tmp_path / "checkpoints" / CKPT).exists()
    left = plan(TINY, {tuple(r[k] for k in MARL_RUNS.key) for r in rows(db)}, tmp_path)
    assert all(t.policy not in ("iql", "qmix") for t in left)
    second = run(TINY, tmp_path, db=db, workers=0)
    assert second["skipped_duplicates"] == 0
    keys = [tuple(r[k] for k in MARL_RUNS.key) for r in rows(db)]
    assert len(keys) == len(set(keys))
    assert set(keys) == expected_keys(TINY)
    again = run(TINY, tmp_path, db=db, workers=0)
    assert again["tasks"] == 0
    for r in rows(db):
        outcomes = json.loads(r["outcomes"])
        assert len(outcomes) == r["episodes"] == TINY.episodes
        k = len(outcomes[0])
        assert r["learner_episodes"] == k * r["episodes"]
        assert sum(r[n] for n in OUTCOME_COLUMNS) == r["learner_episodes"]
        assert r["success"] == sum(c == Outcome.SUCCESS for ep in outcomes for c in ep)
        assert r["timeout"] == sum(c == Outcome.TIMEOUT for ep in outcomes for c in ep)
        assert (r["mean_return"] is None) == (r["policy"] == "scripted")
    # The policies of one test saw the same scenes.
    seeds: dict[tuple, set] = {}
    for r in rows(db):
        test = (r["repetition"], r["test_team"], r["teammates"])
        seeds.setdefault(test, set()).add(r["eval_seed"])
        assert r["eval_seed"] == grid.eval_seed("marl-eval", TINY.seed, *test)
    assert all(len(s) == 1 for s in seeds.values())
    # The database also carries the (empty) single-learner table.
    assert results.read_rows(db, STUDY.also_creates[0]) == []


def test_ray_path_returns_learners_to_the_driver(tmp_path, fake_ray):
    db = tmp_path / "s.sqlite"
    run(TINY, tmp_path, db=db, ray_address="auto", max_tasks=1)
    assert fake_ray.address == "auto" and fake_ray.cpus == 1
    # The remote task had no checkpoint path: the driver saved what it returned.
    assert fake_ray.shipped[0].checkpoint is None
    assert (tmp_path / "checkpoints" / CKPT).exists()
    assert {r["policy"] for r in rows(db)} == {"iql"}


def test_a_checkpoint_trained_otherwise_is_retrained_or_refused(tmp_path):
    run(TINY, tmp_path, db=tmp_path / "a.sqlite", workers=0, max_tasks=1)
    other = dataclasses.replace(
        TINY,
        settings={
            **TINY.settings,
            "value": {**TINY.overrides("iql"), "total_frames": 200},
        },
    )
    with pytest.raises(ValueError, match=rf"{CKPT}.*total_frames"):
        run(
            other,
            tmp_path,
            db=tmp_path / "b.sqlite",
            workers=0,
            max_tasks=1,
            on_mismatch="refuse",
        )
    with pytest.warns(results.GridWarning, match="total_frames"):
        run(other, tmp_path, db=tmp_path / "b.sqlite", workers=0, max_tasks=1)
    assert {r["train_frames"] for r in rows(tmp_path / "b.sqlite")} == {200}


def test_a_presets_task_reaches_training_and_every_test(tmp_path):
    # The no-goal task has only the q sector actions: a heuristic made for the
    # default world would take action q (the goal move) and the env would
    # refuse it, so the follow rows exist only if the task's action set reached
    # the heuristic; the learners' configs carry the task.
    from baselines.studies.marl.study import _config, _test_fields, run_task

    with pytest.raises(ValueError, match="task must be one of"):
        dataclasses.replace(TINY, name="x", task="easy")
    p = dataclasses.replace(
        TINY,
        name="marl-nogoal",
        task="no-goal",
        teammates=("fl-orca",),
        extra_tests=(),
        comparisons=("ddqn", "follow", "scripted"),
    )
    tasks = plan(p, set(), tmp_path)
    learners = [t for t in tasks if t.policy in (*ALGOS, "ddqn")]
    assert learners and all(t.overrides["task"] == "no-goal" for t in learners)
    for t in learners:
        cfg = _config(t)
        assert cfg.task == "no-goal" and cfg.observation == "paper"
    follow = next(t for t in tasks if t.policy == "follow")
    assert _test_fields(follow, "fl-orca") == {"task": "no-goal"}
    result = run_task(dataclasses.replace(follow, seeds=(7,)))
    assert [r["policy"] for r in result.rows] == ["follow"]
    assert result.rows[0]["episodes"] == p.episodes
    # The default world is unchanged: no task in any test's fields.
    default = next(t for t in plan(TINY, set(), tmp_path) if t.policy == "follow")
    assert _test_fields(default, "goal-orca") == {"scripted_policy": "goal-orca"}


def test_a_presets_task_must_fit_its_teammate_conditions():
    # ad-hoc scores in another world (split="test"): refused, naming the task.
    with pytest.raises(ValueError, match="task='ad-hoc' scores in another world"):
        dataclasses.replace(TINY, name="x", task="ad-hoc")
    # A condition that sets the scripted policy is checked against the task at
    # once (not after the training): the unassisted task takes goal-orca fine.
    p = dataclasses.replace(TINY, name="x", task="unassisted")
    assert p.task == "unassisted"


def test_the_suite_task_presets_deploy_the_searched_floor_to_every_seat(tmp_path):
    preset = MARL_PRESETS["marl-unassisted"]
    tasks = plan(preset, set(), tmp_path)
    floor = [t for t in tasks if t.policy == "rule-search"]
    # One search per repetition on the teams' setup, in the task's world.
    assert {t.train for t in floor} == {"10x3/k1/random"}
    assert len(floor) == preset.repetitions
    assert all(t.overrides["task"] == "unassisted" for t in floor)
    assert floor[0].overrides["total_frames"] == 200_000
    # Every test of the preset sees it: both teams, among every teammate kind.
    assert set(floor[0].tests) == set(preset.all_tests())
    trained = {t.policy for t in tasks if t.train != "-"}
    assert trained == {*ALGOS, "ddqn", "ppo", "rule-search"}
