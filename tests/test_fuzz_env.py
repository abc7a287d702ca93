"""Fuzzing the ParallelEnv and its AEC form: reset seeds and options, actions.

Every call either works or raises ValueError/TypeError naming what was wrong;
after a failed call the env is exactly as before (mid-episode state, step count,
agents, generator) and steps and resets normally.
"""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import segswarm
from tests.conftest import far_positions
from tests.fuzz_values import (
    FUZZ,
    anything,
    near_int_list,
    pick,
    some,
    succeeds_or_names,
)

SMALL = dict(n_groups=2, robots_per_group=3, n_learners=2, max_steps=30)
N, M, K, N_ACT = 6, 2, 2, 9


def snapshot(env):
    """Everything a failed call must leave alone."""
    return (
        env.state().copy(),
        env.step_count,
        list(env.agents),
        env.np_random.bit_generator.state,
        env.learner_robots.tolist(),
        env.goals.copy(),
    )


def assert_unchanged(env, before):
    state, count, agents, rng, learners, goals = before
    np.testing.assert_array_equal(env.state(), state)
    assert env.step_count == count and env.agents == agents
    assert env.np_random.bit_generator.state == rng
    assert env.learner_robots.tolist() == learners
    np.testing.assert_array_equal(env.goals, goals)


def assert_usable(env):
    """A valid step (if the episode goes on) and a reset both work."""
    if not env.episode_over:
        obs, *_ = env.step(dict.fromkeys(env.live_agents, N_ACT - 1))
        assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    obs, _ = env.reset(seed=3)
    assert set(obs) == set(env.possible_agents) and env.step_count == 0


def started(finished, steps, seed=0):
    env = segswarm.parallel_env(**SMALL, finished_agents=finished)
    env.reset(seed=seed)
    for _ in range(steps):
        if env.episode_over:
            break
        env.step(dict.fromkeys(env.live_agents, N_ACT - 1))
    return env


point = st.tuples(st.floats(-9, 9), st.floats(-9, 9))
option_values = {
    "groups": some(near_int_list(0, 1, N), valid=st.permutations([0, 0, 0, 1, 1, 1])),
    "goals": some(
        st.one_of(
            st.lists(point, min_size=0, max_size=M + 1),
            st.just([[np.nan, 0.0], [1.0, 1.0]]),
            st.just([[0.0, np.inf], [1.0, 1.0]]),
            st.just([[1, 2], [3, 4]]),
        ),
        valid=st.lists(point, min_size=M, max_size=M).map(np.array),
    ),
    "learner_robots": some(
        st.one_of(
            st.lists(st.integers(0, N - 1), min_size=K, max_size=K),
            near_int_list(0, N - 1, K),
        ),
        valid=st.lists(st.integers(0, N - 1), min_size=K, max_size=K, unique=True),
    ),
    "positions": some(
        st.one_of(
            st.just(far_positions(N - 1)),
            st.just(far_positions(N).tolist()),
            st.just(np.full((N, 2), np.nan)),
        ),
        valid=st.just(far_positions(N)),
    ),
    "learner_robot": anything,  # a typo: warned about, not an error
}
options = pick(
    st.fixed_dictionaries({}, optional=option_values),
    st.fixed_dictionaries({}, optional=option_values),
    st.none(),
    anything,
)
seeds = some(st.integers(-3, 3), valid=st.one_of(st.none(), st.integers(0, 2**40)))


@FUZZ
@given(
    seed=seeds,
    opts=options,
    finished=st.sampled_from(["leave", "stay"]),
    steps=st.integers(0, 3),
)
def test_reset_accepts_or_names_the_option(seed, opts, finished, steps):
    env = started(finished, steps)
    before = snapshot(env)
    names = ["seed", "options", *(opts if isinstance(opts, dict) else ())]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", segswarm.sim.spawn.UnknownOptionWarning)
        ok, _ = succeeds_or_names(lambda: env.reset(seed=seed, options=opts), names)
    if ok:
        assert env.step_count == 0 and env.agents == env.possible_agents
        if isinstance(opts, dict) and opts.get("groups") is not None:
            np.testing.assert_array_equal(env.groups, opts["groups"])
    else:
        assert_unchanged(env, before)
    assert_usable(env)


valid_actions = st.one_of(
    st.integers(0, N_ACT - 1),
    st.integers(0, N_ACT - 1).map(np.int64),
    st.integers(0, N_ACT - 1).map(float),
    st.integers(0, N_ACT - 1).map(lambda a: np.array([a])),
)
action_values = some(
    st.one_of(
        st.integers(-2, N_ACT + 2),
        st.floats(-1, N_ACT + 1),
        st.sampled_from([np.nan, np.inf, 2**70, np.array([1, 2]), None]),
    ),
    valid=valid_actions,
)
agents = st.sampled_from(["learner_0", "learner_1", "learner_7", "robot"])
action_dicts = pick(
    st.fixed_dictionaries({"learner_0": valid_actions, "learner_1": valid_actions}),
    st.fixed_dictionaries({"learner_0": action_values, "learner_1": action_values}),
    st.dictionaries(agents, action_values, max_size=3),
    anything,
)


@FUZZ
@given(
    acts=action_dicts,
    finished=st.sampled_from(["leave", "stay"]),
    steps=st.integers(0, 3),
)
def test_step_accepts_or_names_the_action(acts, finished, steps):
    env = started(finished, steps)
    if env.episode_over:
        env.reset(seed=1)
    before = snapshot(env)
    live = env.live_agents
    ok, out = succeeds_or_names(lambda: env.step(acts), ["action"])
    if ok:
        assert set(live) <= set(out[0]) and env.step_count == before[1] + 1
    else:
        assert_unchanged(env, before)
    assert_usable(env)


@FUZZ
@given(turns=st.lists(action_values, min_size=1, max_size=6))
def test_aec_step_accepts_or_names_the_action(turns):
    aec = segswarm.env(**SMALL)
    aec.reset(seed=0)
    par = aec.unwrapped
    for act in turns:
        if not aec.agents:
            aec.reset(seed=1)
        agent, count = aec.agent_selection, par.step_count
        _, _, term, trunc, _ = aec.last()
        if term or trunc:
            aec.step(None)
            continue
        ok, _ = succeeds_or_names(lambda a=act: aec.step(a), ["action"])
        if not ok:
            # Nothing stored: the same agent is to act, the world did not move.
            assert aec.agent_selection == agent and par.step_count == count
            aec.step(N_ACT - 1)


@FUZZ
@given(render_mode=some(st.sampled_from(["rgb_array", "human", "ansi"])))
def test_render_mode_accepts_or_names_itself(render_mode):
    ok, env = succeeds_or_names(
        lambda: segswarm.parallel_env(render_mode=render_mode), ["render_mode"]
    )
    if ok:
        assert env.render_mode == render_mode
