"""Hypothesis fuzzing: every input works or raises ValueError/TypeError naming it."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import segswarm
from segswarm.config import SegregationConfig

FIELDS = {
    "n_groups": st.one_of(st.integers(-2, 5), st.floats(0, 4), st.just(True)),
    "robots_per_group": st.one_of(st.integers(-1, 6), st.just("5")),
    "n_learners": st.one_of(st.integers(-1, 12), st.just("all"), st.just("x")),
    "r1": st.one_of(st.floats(-1, 3), st.just(float("nan"))),
    "r2": st.one_of(st.floats(-1, 3), st.just(float("inf"))),
    "n_sectors": st.integers(-1, 12),
    "speed": st.one_of(st.floats(-1, 3), st.just(float("nan")), st.just(float("inf"))),
    "substeps": st.integers(0, 4),
    "layout": st.sampled_from(["circle", "line", "ring"]),
    "sensing": st.sampled_from(["local", "global", "radar"]),
    "observation": st.sampled_from(["paper", "paper+goal", "full"]),
    "max_steps": st.integers(-1, 50),
    "scripted_policy": st.sampled_from(["fl-orca", "goal-orca", "boids"]),
    "spawn_radius": st.one_of(st.none(), st.floats(-1, 10)),
    "finished_agents": st.sampled_from(["leave", "stay", "freeze"]),
    "bogus_key": st.integers(),
}

configs = st.dictionaries(st.sampled_from(sorted(FIELDS)), st.none()).flatmap(
    lambda d: st.fixed_dictionaries({k: FIELDS[k] for k in d})
)


def _names_a_field(exc: Exception, kw: dict) -> bool:
    msg = str(exc)
    return any(k in msg for k in [*kw, *FIELDS, "n_learners", "r1", "r2"])


@settings(
    max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(configs)
def test_config_fuzz(kw):
    try:
        cfg = SegregationConfig.from_kwargs(**kw)
    except (ValueError, TypeError) as exc:
        assert _names_a_field(exc, kw), str(exc)
        return
    assert cfg.n_robots == cfg.n_groups * cfg.robots_per_group
    assert 0 < cfg.r1 < cfg.r2 and cfg.robots_per_group >= 2


SMALL = dict(n_groups=2, robots_per_group=3, n_learners=2, max_steps=30)

option_values = st.fixed_dictionaries(
    {},
    optional={
        "positions": st.one_of(
            st.lists(
                st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=5, max_size=7
            ),
            st.just([[np.nan, 0.0]] * 6),
        ),
        "groups": st.lists(st.integers(-1, 2), min_size=5, max_size=7),
        "goals": st.lists(
            st.tuples(st.floats(-9, 9), st.floats(-9, 9)), min_size=1, max_size=3
        ),
        "learner_robots": st.lists(st.integers(-1, 7), min_size=0, max_size=3),
    },
)
actions = st.one_of(
    st.integers(-2, 10),
    st.floats(-1, 10),
    st.just(float("nan")),
    st.just("a"),
    st.none(),
    st.just([1, 2]),
    st.booleans(),
)


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    options=option_values,
    seed=st.integers(0, 2**16),
    acts=st.lists(actions, max_size=6),
    finished=st.sampled_from(["leave", "stay"]),
)
def test_env_fuzz(options, seed, acts, finished):
    env = segswarm.parallel_env(**SMALL, finished_agents=finished)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env.reset(seed=seed, options=options)
    except (ValueError, TypeError) as exc:
        assert any(k in str(exc) for k in options), str(exc)
        env.reset(seed=seed)
    for act in acts:
        if env.episode_over:
            env.reset()
        before = env.step_count
        try:
            env.step(dict.fromkeys(env.agents, act))
        except (ValueError, TypeError) as exc:
            assert "learner_" in str(exc), str(exc)
            assert env.step_count == before
        # Usable afterwards: a valid step always works.
        if env.episode_over:
            env.reset()
        live = list(env.agents)
        obs, *_ = env.step(dict.fromkeys(live, 8))
        assert set(obs) == set(live)
        for a, o in obs.items():
            assert env.observation_space(a).contains(o)
