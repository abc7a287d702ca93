"""Config and input validation: clear errors naming the field; env stays usable."""

from __future__ import annotations

import numpy as np
import pytest

import segswarm
from segswarm.config import SegregationConfig

BAD = [
    (dict(r1=1.5), ValueError, "r1"),
    (dict(r1=2.0), ValueError, "r1"),
    (dict(n_sectors=0), ValueError, "n_sectors"),
    (dict(robots_per_group=1), ValueError, "robots_per_group"),
    (dict(speed=-1.0), ValueError, "speed"),
    (dict(speed=float("nan")), ValueError, "speed"),
    (dict(n_learners=11), ValueError, "n_learners"),
    (dict(n_learners="some"), ValueError, "n_learners"),
    (dict(n_groups=2.5), TypeError, "n_groups"),
    (dict(n_groups=True), TypeError, "n_groups"),
    (dict(layout="spiral"), ValueError, "layout"),
    (dict(sensing="psychic"), ValueError, "sensing"),
    (dict(observation="pixels"), ValueError, "observation"),
    (dict(scripted_policy="boids"), ValueError, "scripted_policy"),
    (dict(max_steps=0), ValueError, "max_steps"),
    (dict(dt="0.1"), TypeError, "dt"),
    (dict(learner_groups=(0, 1)), ValueError, "learner_groups"),
    (dict(learner_groups=(5,)), ValueError, "learner_groups"),
    (dict(policy_params={"d_sepp": 0.3}), TypeError, "d_sep"),
    (dict(policy_params={"d_sep": -0.3}), ValueError, "d_sep"),
]


@pytest.mark.parametrize(("kw", "exc", "field"), BAD, ids=[str(b[0]) for b in BAD])
def test_bad_config_names_the_field(kw, exc, field):
    with pytest.raises(exc, match=field):
        SegregationConfig.from_kwargs(**kw)
    with pytest.raises(exc, match=field):
        segswarm.parallel_env(**kw)


def test_unknown_key_suggests_nearest():
    with pytest.raises(TypeError, match="did you mean 'robots_per_group'"):
        segswarm.parallel_env(robot_per_group=5)


def test_config_is_frozen_and_derived_values():
    cfg = SegregationConfig(n_groups=8, robots_per_group=25, n_learners="all")
    assert cfg.n_robots == 200 and cfg.num_learners == 200
    with pytest.raises(AttributeError):
        cfg.n_groups = 3  # type: ignore[misc]
    assert cfg.replace(n_groups=2).n_robots == 50
    with pytest.raises(ValueError, match="r1"):
        cfg.replace(r1=3.0)


@pytest.fixture
def env():
    e = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=2)
    e.reset(seed=0)
    return e


@pytest.mark.parametrize(
    ("action", "exc"),
    [
        (9, ValueError),
        (-1, ValueError),
        (2.5, ValueError),
        (float("nan"), ValueError),
        ("3", TypeError),
        (True, TypeError),
        ([1, 2], ValueError),
        (None, TypeError),
    ],
)
def test_bad_action_raises_and_env_stays_usable(env, action, exc):
    before = env.positions
    with pytest.raises(exc, match="learner_0"):
        env.step({"learner_0": action, "learner_1": 0})
    assert np.array_equal(env.positions, before) and env.step_count == 0
    env.step({"learner_0": 0, "learner_1": 0})
    assert env.step_count == 1


def test_accepted_action_forms(env):
    env.step({"learner_0": np.int64(3), "learner_1": np.array([8])})
    env.step({"learner_0": np.array(2), "learner_1": 4.0})
    assert env.step_count == 2


def test_unknown_and_missing_agents(env):
    with pytest.raises(ValueError, match="learner_7"):
        env.step({"learner_0": 0, "learner_1": 0, "learner_7": 0})
    with pytest.raises(ValueError, match="missing action for live agent 'learner_1'"):
        env.step({"learner_0": 0})
    with pytest.raises(ValueError, match="unknown agent"):
        env.observation_space("learner_9")
    env.step({"learner_0": 0, "learner_1": 0})


BAD_OPTIONS = [
    ({"positions": np.zeros((3, 2))}, ValueError, "positions"),
    ({"positions": np.full((10, 2), np.nan)}, ValueError, "positions"),
    ({"positions": np.zeros((10, 2))}, ValueError, "overlap"),
    ({"groups": np.zeros(10, dtype=int)}, ValueError, "groups"),
    ({"groups": np.arange(10)}, ValueError, "groups"),
    ({"groups": np.zeros(10)}, TypeError, "groups"),
    ({"goals": np.zeros((3, 2))}, ValueError, "goals"),
    ({"learner_robots": [0]}, ValueError, "learner_robots"),
    ({"learner_robots": [0, 0]}, ValueError, "learner_robots"),
    ({"learner_robots": [0, 99]}, ValueError, "learner_robots"),
]


@pytest.mark.parametrize(
    ("opts", "exc", "field"),
    BAD_OPTIONS,
    ids=[str(list(o[0])) + o[2] for o in BAD_OPTIONS],
)
def test_bad_reset_options(env, opts, exc, field):
    env.step({"learner_0": 0, "learner_1": 0})
    snap = env.positions
    with pytest.raises(exc, match=field):
        env.reset(seed=1, options=opts)
    # The failed reset changed nothing: the episode goes on.
    assert np.array_equal(env.positions, snap) and env.step_count == 1
    env.step({"learner_0": 0, "learner_1": 0})
    obs, _ = env.reset(seed=1)
    assert env.step_count == 0 and set(obs) == {"learner_0", "learner_1"}


def test_bad_seed(env):
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-3)


def test_unknown_option_warns():
    env = segswarm.parallel_env()
    with pytest.warns(UserWarning, match="learner_robot"):
        env.reset(seed=0, options={"learner_robot": [0]})


def test_custom_scene_is_used():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=2)
    pos = np.array([[0, 0], [1, 0], [5, 5], [6, 5]], dtype=float)
    groups = np.array([1, 0, 1, 0])
    goals = np.array([[3.0, 3.0], [-3.0, -3.0]])
    env.reset(
        seed=0,
        options={
            "positions": pos,
            "groups": groups,
            "goals": goals,
            "learner_robots": [2],
        },
    )
    assert np.array_equal(env.positions, pos)
    assert np.array_equal(env.groups, groups)
    assert np.array_equal(env.goals, goals)
    assert env.learner_robots.tolist() == [2]
    st = env.state()
    assert st[2, 4 + 1] == 1.0 and st[1, 4 + 0] == 1.0
