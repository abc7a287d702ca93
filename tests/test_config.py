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


NUMPY_SCALARS = [
    ("n_groups", np.int64(3), 3),
    ("robots_per_group", np.uint8(4), 4),
    ("n_learners", np.int32(2), 2),
    ("r1", np.float32(0.75), 0.75),
    ("speed", np.float64(0.5), 0.5),
    ("max_steps", np.int16(7), 7),
    ("spawn_radius", np.float16(6.0), 6.0),
]


@pytest.mark.parametrize(("name", "value", "plain"), NUMPY_SCALARS)
def test_numpy_scalars_are_stored_as_python_values(name, value, plain):
    cfg = SegregationConfig(**{name: value})
    stored = getattr(cfg, name)
    assert stored == plain and type(stored) is type(plain)
    assert cfg == SegregationConfig(**{name: plain})
    assert hash(cfg) == hash(SegregationConfig(**{name: plain}))
    assert "np." not in repr(cfg)


def test_numpy_bools_are_not_ints():
    with pytest.raises(TypeError, match="n_groups must be an int: got bool"):
        SegregationConfig(n_groups=np.bool_(True))
    with pytest.raises(TypeError, match="r1 must be a real number: got bool"):
        SegregationConfig(r1=np.bool_(False))


def test_learner_groups_from_any_list_tuple_or_array():
    want = SegregationConfig(n_learners=2, learner_groups=(1, 0))
    for spelt in ([1, 0], np.array([1, 0]), (np.int64(1), 0)):
        cfg = SegregationConfig(n_learners=2, learner_groups=spelt)
        assert cfg == want and type(cfg.learner_groups[0]) is int
    # No learners: an empty list is the one right answer.
    assert SegregationConfig(n_learners=0, learner_groups=[]).learner_groups == ()
    with pytest.raises(ValueError, match=r"one entry per learner \(1\): got 0"):
        SegregationConfig(learner_groups=())
    with pytest.raises(TypeError, match="learner_groups must be a tuple of ints"):
        SegregationConfig(learner_groups="0")
    with pytest.raises(ValueError, match=r"learner_groups\[1\] must be \[0, 1\]"):
        SegregationConfig(n_learners=2, learner_groups=[0, 2])


def test_policy_params_are_checked_copied_and_plain():
    params = {"orca_tau": np.float32(2.0)}
    cfg = SegregationConfig(policy_params=params)
    params["orca_tau"] = -1.0  # the caller's dict is not the config's
    assert cfg.policy_params == {"orca_tau": 2.0}
    assert type(cfg.policy_params["orca_tau"]) is float
    assert cfg.policy_config().orca_tau == 2.0
    with pytest.raises(TypeError, match="policy_params keys must be str: got 1"):
        SegregationConfig(policy_params={1: 2.0})
    with pytest.raises(ValueError, match="policy_params of 'fl-orca': orca_tau"):
        SegregationConfig(policy_params={"orca_tau": 0.0})
    with pytest.raises(TypeError, match="policy_params must be a mapping"):
        SegregationConfig(policy_params=None)


def test_config_is_hashable_and_json_clean():
    import dataclasses
    import json

    a = SegregationConfig(policy_params={"orca_tau": 2.0})
    b = SegregationConfig(policy_params={"orca_tau": 2.0})
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert json.loads(json.dumps(dataclasses.asdict(a)))["policy_params"] == {
        "orca_tau": 2.0
    }


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(r1=10**400), r"r1 must be in \(0, inf\): got 1000.*\.\.\.$"),
        (dict(robot_radius=0.19), r"spawn_spacing must be in \[2\*robot_radius=0\.38"),
        (
            dict(collision_slop=0.5),
            r"collision_slop must be in \[0, robot_radius=0\.1\]",
        ),
        (dict(n_learners=None), r"n_learners must be an int in \[0, 10\] or 'all'"),
    ],
)
def test_messages_name_every_field_involved(kw, match):
    with pytest.raises((TypeError, ValueError), match=match):
        SegregationConfig(**kw)


def test_empty_learner_robots_with_no_learners():
    env = segswarm.parallel_env(n_learners=0)
    obs, _ = env.reset(seed=0, options={"learner_robots": []})
    assert obs == {} and env.learner_robots.tolist() == []


MORE_BAD_OPTIONS = [
    ({"goals": [[np.nan, 0.0], [0.0, 0.0]]}, ValueError, r"goals'\] must be finite"),
    ({"goals": "ab"}, TypeError, r"goals'\] must be an array of reals"),
    ({"goals": [[1 + 1j, 0], [0, 0]]}, TypeError, r"goals'\] must hold reals"),
    ({"groups": [0] * 5 + [1.0] * 5}, TypeError, r"groups'\] must hold ints"),
    ({"groups": [[0, 1], [0]]}, TypeError, r"groups'\] must be an array of ints"),
    (
        {"learner_robots": np.array([2**63, 1], dtype=np.uint64)},
        ValueError,
        r"learner_robots'\] must be ints in \[0, 10\): got min 1, "
        r"max 9223372036854775808",
    ),
    (
        {"learner_robots": [3, 3]},
        ValueError,
        r"must be 2 distinct robots: got \[3, 3\]",
    ),
    ({"learner_robots": [True, False]}, TypeError, r"learner_robots'\] must hold ints"),
]


@pytest.mark.parametrize(
    ("opts", "exc", "match"),
    MORE_BAD_OPTIONS,
    ids=[m[2][:24] for m in MORE_BAD_OPTIONS],
)
def test_more_bad_reset_options(env, opts, exc, match):
    env.step({"learner_0": 0, "learner_1": 0})
    state, rng = env.state(), env.np_random.bit_generator.state
    with pytest.raises(exc, match=match):
        env.reset(options=opts)
    np.testing.assert_array_equal(env.state(), state)
    assert env.np_random.bit_generator.state == rng and env.step_count == 1
    env.step({"learner_0": 0, "learner_1": 0})


def test_options_must_be_a_dict(env):
    with pytest.raises(TypeError, match="options must be a dict or None: got list"):
        env.reset(options=[("groups", None)])


def test_tunnelling_message_for_a_radius_no_substeps_can_fix():
    with pytest.raises(ValueError, match="would be needed: lower speed\\*dt or raise"):
        SegregationConfig(robot_radius=2.2e-311)
    with pytest.raises(ValueError, match="raise substeps to at least 5"):
        SegregationConfig(robot_radius=0.04, r1=0.5)
