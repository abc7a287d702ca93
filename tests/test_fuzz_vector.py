"""Fuzzing the vector env: reset seeds and options, the (B,) actions array.

A call either works or raises ValueError/TypeError naming what was wrong; after
a failed call no world has changed, and the vector env steps and resets.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from segswarm.vector import SegregationVectorEnv
from tests.fuzz_values import (
    FUZZ_SLOW,
    anything,
    near_int_list,
    pick,
    some,
    succeeds_or_names,
)

# Unknown option names are warned about (once per world), as in a lone env.
pytestmark = pytest.mark.filterwarnings(
    "ignore::segswarm.sim.spawn.UnknownOptionWarning"
)

B, N, N_ACT = 3, 6, 9
KW = dict(n_groups=2, robots_per_group=3, max_steps=20)


def started(steps):
    venv = SegregationVectorEnv(B, **KW)
    venv.reset(seed=0)
    for _ in range(steps):
        venv.step(np.full(B, N_ACT - 1))
    return venv


def snapshot(venv):
    return [
        (e.state().copy(), e.step_count, e.np_random.bit_generator.state)
        for e in venv.envs
    ]


def assert_unchanged(venv, before):
    for e, (state, count, rng) in zip(venv.envs, before, strict=True):
        np.testing.assert_array_equal(e.state(), state)
        assert e.step_count == count and e.np_random.bit_generator.state == rng


def assert_usable(venv):
    obs, rew, *_ = venv.step(np.full(B, N_ACT - 1))
    assert obs.shape == (B, 16) and rew.shape == (B,)
    obs, _ = venv.reset(seed=5)
    assert all(e.step_count == 0 for e in venv.envs)


seed_ints = st.integers(0, 2**40)
seeds = some(
    st.one_of(
        st.integers(-3, -1),
        st.floats(0, 5),
        st.lists(st.one_of(st.integers(-2, 9), st.none()), max_size=B + 1),
        st.lists(st.booleans(), min_size=B, max_size=B),
        st.text(min_size=B, max_size=B),
        st.lists(seed_ints, min_size=B, max_size=B).map(
            lambda v: np.array(v).reshape(1, B)
        ),
    ),
    valid=st.one_of(
        st.none(),
        seed_ints,
        seed_ints.map(np.int64),
        st.lists(st.one_of(seed_ints, st.none()), min_size=B, max_size=B),
        st.lists(seed_ints, min_size=B, max_size=B).map(np.array),
        st.lists(seed_ints, min_size=B, max_size=B).map(tuple),
    ),
)
options = pick(
    st.none(),
    st.fixed_dictionaries(
        {},
        optional={
            "groups": some(
                near_int_list(0, 1, N), valid=st.permutations([0, 0, 0, 1, 1, 1])
            ),
            "learner_robots": some(
                near_int_list(0, N - 1, 1),
                valid=st.lists(st.integers(0, N - 1), min_size=1, max_size=1),
            ),
        },
    ),
    anything,
)


@FUZZ_SLOW
@given(seed=seeds, opts=options, steps=st.integers(0, 2))
def test_vector_reset_accepts_or_names_the_seed(seed, opts, steps):
    venv = started(steps)
    before = snapshot(venv)
    names = ["seed", "options"]
    ok, out = succeeds_or_names(lambda: venv.reset(seed=seed, options=opts), names)
    if ok:
        assert out[0].shape == (B, 16)
        assert all(e.step_count == 0 for e in venv.envs)
    else:
        assert_unchanged(venv, before)
    assert_usable(venv)


ints = st.integers(0, N_ACT - 1)
actions = some(
    st.one_of(
        st.lists(st.integers(-1, N_ACT), min_size=B - 1, max_size=B + 1),
        st.lists(st.floats(-1, N_ACT) | st.just(np.nan), min_size=B, max_size=B).map(
            np.array
        ),
        st.lists(ints, min_size=B, max_size=B).map(lambda v: np.array(v)[:, None]),
        st.lists(st.booleans(), min_size=B, max_size=B).map(np.array),
        st.lists(st.text(max_size=1), min_size=B, max_size=B),
        st.just([[1], [1, 2], [3]]),
        st.just([1, None, 2]),
    ),
    valid=st.one_of(
        st.lists(ints, min_size=B, max_size=B),
        st.lists(ints, min_size=B, max_size=B).map(np.array),
        st.lists(ints, min_size=B, max_size=B).map(
            lambda v: np.array(v, dtype=np.uint8)
        ),
        st.lists(ints.map(float), min_size=B, max_size=B).map(np.array),
    ),
)


@FUZZ_SLOW
@given(acts=actions, steps=st.integers(0, 2))
def test_vector_step_accepts_or_names_the_actions(acts, steps):
    venv = started(steps)
    before = snapshot(venv)
    ok, out = succeeds_or_names(lambda: venv.step(acts), ["action"])
    if ok:
        assert out[0].shape == (B, 16)
    else:
        assert_unchanged(venv, before)
    assert_usable(venv)
