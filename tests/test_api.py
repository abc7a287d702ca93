"""PettingZoo's and Gymnasium's own checkers, registration, spaces."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import (
    api_test,
    parallel_api_test,
    render_test,
    seed_test,
    state_test,
)
from pettingzoo.utils.conversions import parallel_to_aec

import segswarm
from segswarm.env import INFO_KEYS, STAGES
from segswarm.sim.spawn import UnknownOptionWarning

SETUPS = [
    dict(n_groups=2, robots_per_group=5),
    dict(n_groups=3, robots_per_group=4, n_learners=3, observation="paper+goal"),
    dict(n_groups=1, robots_per_group=3, sensing="global", layout="line"),
]


@pytest.mark.parametrize(
    "kw", SETUPS, ids=lambda kw: "-".join(f"{v}" for v in kw.values())
)
def test_parallel_api(kw):
    parallel_api_test(segswarm.parallel_env(max_steps=150, **kw), num_cycles=300)


def test_unknown_reset_options_warn_but_the_api_checkers_probe_does_not():
    # parallel_api_test resets with options={"options": 1}: no warning there
    # (the suite turns segswarm's warnings into errors), one for a typo.
    env = segswarm.parallel_env(n_groups=2, robots_per_group=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0, options={"options": 1})
    with pytest.warns(UnknownOptionWarning, match="'posiitons'"):
        env.reset(seed=0, options={"posiitons": None})
    with pytest.warns(UnknownOptionWarning, match="'options'"):
        env.reset(seed=0, options={"options": {"positions": None}})


@pytest.mark.parametrize("kw", SETUPS[:2], ids=["5r×2g", "4r×3g-3l"])
def test_aec_api(kw):
    api_test(segswarm.env(max_steps=150, **kw), num_cycles=300)


def test_seed_test_aec():
    seed_test(
        lambda: segswarm.env(n_groups=2, robots_per_group=5, max_steps=100),
        num_cycles=200,
    )


def test_render_test():
    render_test(
        lambda render_mode=None: segswarm.env(render_mode=render_mode, max_steps=20)
    )


def test_state_test():
    state_test(
        segswarm.env(n_learners=2), segswarm.parallel_env(n_learners=2), num_cycles=20
    )


def test_gymnasium_check_env():
    env = gymnasium.make("segswarm/Segregation-v1", max_steps=100)
    check_env(env.unwrapped, skip_render_check=True)


def test_registry_make_parallel_and_gymnasium():
    par = pettingzoo.make(
        "parallel", "segswarm/Segregation-v1", n_groups=3, robots_per_group=4
    )
    assert isinstance(par, segswarm.SegregationEnv)
    assert par.config.n_robots == 12
    gym_env = gymnasium.make("segswarm/Segregation-v1", n_groups=3, robots_per_group=4)
    obs, info = gym_env.reset(seed=3)
    assert obs.shape == (16,)
    assert set(info) == set(INFO_KEYS)
    obs2, rew, _term, _trunc, info = gym_env.step(8)
    assert gym_env.observation_space.contains(obs2)
    assert isinstance(rew, float)


def test_gym_view_rejects_many_learners():
    with pytest.raises(ValueError, match="n_learners"):
        segswarm.SegregationGymEnv(n_learners=2)


def test_spaces_and_state_shape():
    env = segswarm.parallel_env(n_groups=3, robots_per_group=4, n_learners=2)
    obs, _infos = env.reset(seed=0)
    assert env.agents == ["learner_0", "learner_1"]
    assert env.action_space("learner_0") == gymnasium.spaces.Discrete(9)
    space = env.observation_space("learner_1")
    assert space.shape == (16,) and space.high[0] == 11
    for a in env.agents:
        assert space.contains(obs[a])
    st = env.state()
    assert st.shape == (12, 7) == env.state_space.shape
    assert st.dtype == np.float32
    assert np.array_equal(st[:, 4:].sum(1), np.ones(12))
    assert np.array_equal(st[:, 4:].argmax(1), env.groups)
    assert np.allclose(st[:, :2], env.positions)


def test_aec_conversion_keeps_agents():
    aec = parallel_to_aec(segswarm.parallel_env(n_learners=2))
    aec.reset(seed=1)
    assert aec.agents == ["learner_0", "learner_1"]


def test_zero_learners_runs_scripted_swarm():
    env = segswarm.parallel_env(n_learners=0, max_steps=30)
    obs, infos = env.reset(seed=0)
    assert obs == {} and infos == {} and env.agents == []
    p0 = env.positions
    for _ in range(30):
        out = env.step({})
        assert out == ({}, {}, {}, {}, {})
    assert np.linalg.norm(env.positions - p0, axis=1).mean() > 1.0
    assert env.episode_over
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=1)
    env.step({})
    assert env.step_count == 1


def test_segregation_info_subsamples_huge_groups():
    env = segswarm.parallel_env(n_groups=3, robots_per_group=10, segregation_sample=4)
    _, infos = env.reset(seed=0)
    sample = env.episode.segregation_sample
    assert np.bincount(env.groups[sample]).tolist() == [4, 4, 4]
    assert infos["learner_0"]["swarm_segregated"] == 1  # spawn is segregated
    exact = segswarm.parallel_env(n_groups=3, robots_per_group=10)
    exact.reset(seed=0)
    assert exact.episode.segregation_sample is None


def test_stage_seconds_accumulate_and_can_be_zeroed():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5)
    env.reset(seed=0)
    for _ in range(3):
        env.step({"learner_0": 8})
    stages = STAGES
    assert tuple(env.stage_seconds) == stages
    assert all(v > 0 for v in env.stage_seconds.values())
    env.stage_seconds = dict.fromkeys(stages, 0.0)
    assert set(env.stage_seconds.values()) == {0.0}
    env.step({"learner_0": 8})
    assert all(v > 0 for v in env.stage_seconds.values())


def test_aec_form_needs_a_learner():
    with pytest.raises(ValueError, match=r"n_learners must be >= 1 for the AEC form"):
        segswarm.env(n_learners=0)


def test_aec_invalid_action_is_refused_at_its_turn_and_not_kept():
    aec = segswarm.env(n_learners=2)
    aec.reset(seed=0)
    with pytest.raises(ValueError, match=r"action for 'learner_0' must be in \[0, 9\)"):
        aec.step(99)
    # Nothing was stored: learner_0 is still to act, and a valid turn works.
    assert aec.agent_selection == "learner_0"
    aec.step(8)
    aec.step(8)
    assert aec.unwrapped.step_count == 1


def test_two_phase_reset_is_reset_and_cancel_puts_the_draw_back():
    kw = dict(n_groups=2, robots_per_group=5)
    one, two = segswarm.parallel_env(**kw), segswarm.parallel_env(**kw)
    for seed in (3, None):
        obs, infos = one.reset(seed=seed)
        obs2, infos2 = two.begin_reset(two.prepare_reset(seed=seed))
        if seed is not None:
            np.testing.assert_array_equal(obs["learner_0"], obs2["learner_0"])
            assert infos == infos2 and one.np_random_seed == two.np_random_seed
    # Unseeded, the scene comes from the env's own stream: cancelling puts the
    # draw back, so the next reset is the one a plain reset would have been.
    one.reset(seed=5)
    two.reset(seed=5)
    state = two.np_random.bit_generator.state
    two.cancel_reset(two.prepare_reset())
    assert two.np_random.bit_generator.state == state
    np.testing.assert_array_equal(
        one.reset()[0]["learner_0"], two.reset()[0]["learner_0"]
    )
    state = two.np_random.bit_generator.state
    with pytest.raises(ValueError, match="seed"):
        two.prepare_reset(seed=-1)
    assert two.np_random.bit_generator.state == state
