"""The task suite (segswarm.tasks): registry, ids, splits, scores."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from pettingzoo.env_registry import registration as pz_registration

import segswarm
from segswarm.config import SegregationConfig
from segswarm.policies import POLICIES, zoo
from segswarm.tasks import TASKS, Score, get_task, normalised_score, parse_setup

NAMES = list(TASKS)


def test_the_suite_has_the_required_tasks_in_ladder_order():
    assert len(TASKS) >= 6
    assert {"paper", "assisted", "reciprocal", "no-goal", "crowded", "ad-hoc"} <= set(
        TASKS
    )
    rungs = [t.rung for t in TASKS.values()]
    assert rungs == sorted(rungs) == list(range(1, len(TASKS) + 1))


def test_the_default_id_is_unchanged_and_is_the_assisted_task():
    env = gymnasium.make("segswarm/Segregation-v1").unwrapped
    assert env.config == SegregationConfig()
    assert get_task("assisted").config() == SegregationConfig()


@pytest.mark.parametrize("name", NAMES)
def test_every_task_round_trips_through_both_registries(name):
    task = get_task(name)
    want = task.config()
    par = pz_registration.make("parallel", task.id)
    gym = gymnasium.make(task.id).unwrapped
    direct = segswarm.make_task(name)
    for env in (par, gym, direct, segswarm.parallel_env(task=name)):
        assert env.config == want
    assert task.id == f"segswarm/Segregation-{task.title}-v1"
    assert task.id in gymnasium.registry and task.id in pz_registration.aec_registry


@pytest.mark.parametrize("name", NAMES)
def test_every_task_validates_on_every_setup_and_split(name):
    task = get_task(name)
    assert task.summary and task.tests and task.cite_for and task.train_frames > 0
    for setup in task.setups:
        robots, groups = parse_setup(setup)
        for split in ("train", "test"):
            cfg = task.config(split, setup)
            assert (cfg.robots_per_group, cfg.n_groups) == (robots, groups)


def test_keywords_override_a_task_and_bad_uses_are_errors():
    env = segswarm.parallel_env(task="paper", robots_per_group=10, n_groups=3)
    assert (env.config.robots_per_group, env.config.n_groups) == (10, 3)
    assert env.config.policy_config().variant == "paper"
    with pytest.raises(ValueError, match="task must be one of"):
        segswarm.make_task("easy")
    with pytest.raises(TypeError, match="config or a task"):
        segswarm.parallel_env(SegregationConfig(), task="paper")
    with pytest.raises(ValueError, match="needs a task"):
        segswarm.parallel_env(split="test")
    with pytest.raises(ValueError, match="split must be one of"):
        segswarm.make_task("paper", split="validation")


def test_the_ad_hoc_task_trains_and_scores_among_disjoint_zoo_members():
    task = get_task("ad-hoc")
    train, test = task.config("train"), task.config("test")
    assert train.teammates == zoo.TRAIN and test.teammates == zoo.TEST
    assert not set(zoo.TRAIN) & set(zoo.TEST)
    assert set(zoo.TRAIN) | set(zoo.TEST) <= set(POLICIES)
    env = gymnasium.make(task.id, split="test").unwrapped
    assert env.config.teammates == zoo.TEST


def test_stored_scores_cover_every_setup_when_measured():
    for task in TASKS.values():
        if not task.scores:
            continue
        assert set(task.scores) == set(task.setups), task.name
        assert task.measured
        for s in task.scores.values():
            assert isinstance(s, Score) and s.episodes > 0
            assert 0.0 <= s.floor <= 1.0 and 0.0 <= s.ceiling <= 1.0
            assert s.floor == max(s.heuristics.values())


def test_normalised_score():
    assert normalised_score(0.2, 0.2, 1.0) == 0.0
    assert normalised_score(1.0, 0.2, 1.0) == 1.0
    assert normalised_score(0.0, 0.5, 1.0) == -1.0
    assert math.isnan(normalised_score(0.5, 0.97, 1.0))
    task = next(iter(TASKS.values()))
    assert math.isnan(task.normalised("999x9", 0.5))


def test_parse_setup():
    assert parse_setup("25x8") == (25, 8)
    with pytest.raises(ValueError, match="ROBOTSr×GROUPSg"):
        parse_setup("8 groups")


def test_a_task_env_is_seeded_like_any_env():
    a, b = segswarm.make_task("unassisted"), segswarm.make_task("unassisted")
    a.reset(seed=3)
    b.reset(seed=3)
    for _ in range(20):
        a.step({"learner_0": 8})
        b.step({"learner_0": 8})
    assert np.array_equal(a.state(), b.state())


def test_v2_is_the_unassisted_task_at_10x3_in_both_registries():
    from segswarm.registration import V2_SETUP, V2_TASK

    want = get_task(V2_TASK).config("train", "10x3")
    assert (V2_TASK, V2_SETUP) == ("unassisted", (10, 3))
    assert (want.learner_avoidance, want.learner_in_group) == ("none", "none")
    envs = [
        gymnasium.make(segswarm.ENV_ID_V2).unwrapped,
        pz_registration.make("parallel", segswarm.ENV_ID_V2),
    ]
    for env in envs:
        assert env.config == want
    assert (want.robots_per_group, want.n_groups) == (10, 3)
    # keywords still override it; -v1 is untouched
    small = gymnasium.make(segswarm.ENV_ID_V2, robots_per_group=5).unwrapped
    assert small.config == get_task(V2_TASK).config("train", "5x3")
    assert gymnasium.make(segswarm.ENV_ID).unwrapped.config == SegregationConfig()
