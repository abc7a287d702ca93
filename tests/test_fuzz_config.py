"""Fuzzing the config: any value of any type is accepted, or named in the error."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import segswarm
from segswarm.config import SegregationConfig
from tests.fuzz_values import (
    FUZZ,
    anything,
    numpy_scalars,
    plain,
    some,
    succeeds_or_names,
)


def ints(lo: int, hi: int) -> st.SearchStrategy:
    """Ints around [lo, hi], as Python or numpy ints."""
    base = st.integers(lo - 2, hi + 2)
    return st.one_of(base, base.map(np.int64), base.map(np.int16))


def reals(lo: float, hi: float) -> st.SearchStrategy:
    """Reals around [lo, hi], as Python or numpy floats, NaN and inf included."""
    base = st.floats(lo - 1, hi + 1)
    return st.one_of(
        base,
        base.map(np.float32),
        base.map(np.float64),
        st.sampled_from([float("nan"), float("inf"), -float("inf")]),
        st.integers(int(lo) - 1, int(hi) + 1),
    )


NEAR = {
    "n_groups": ints(1, 4),
    "robots_per_group": ints(2, 5),
    "n_learners": st.one_of(ints(0, 6), st.sampled_from(["all", "ALL", "some"])),
    "learner_groups": st.one_of(
        st.none(),
        st.lists(ints(0, 2), max_size=4),
        st.lists(ints(0, 2), max_size=4).map(tuple),
        st.lists(st.integers(0, 2), max_size=4).map(np.array),
    ),
    "learner_placement": st.sampled_from(["random", "one-per-group", "one-group", "x"]),
    "finished_agents": st.sampled_from(["leave", "stay", "freeze"]),
    "robot_radius": reals(0.0, 0.2),
    "r1": reals(0.2, 1.0),
    "r2": reals(0.5, 2.0),
    "n_sectors": ints(1, 12),
    "speed": reals(0.0, 2.0),
    "dt": reals(0.0, 0.2),
    "substeps": ints(1, 4),
    "layout": st.sampled_from(["circle", "line", "ring"]),
    "spawn_radius": st.one_of(st.none(), reals(0.0, 10.0)),
    "spawn_spacing": reals(0.2, 0.5),
    "max_steps": ints(1, 20),
    "reward_scale": reals(0.0, 2.0),
    "sensing": st.sampled_from(["local", "global", "radar"]),
    "observation": st.sampled_from(["paper", "paper+goal", "full"]),
    "scripted_policy": st.sampled_from(["fl-orca", "goal-orca", "boids"]),
    "max_neighbors": ints(1, 12),
    "collision_slop": reals(0.0, 0.01),
    "segregation_sample": ints(2, 8),
    "policy_params": st.one_of(
        st.just({}),
        st.dictionaries(
            st.sampled_from(
                ["orca_tau", "cohesion", "variant", "d_sepp", "orca_margin"]
            ),
            st.one_of(reals(0.0, 3.0), st.sampled_from(["paper", "segswarm"])),
            max_size=2,
        ),
        st.dictionaries(st.integers(0, 2), st.integers(), max_size=1),
    ),
}
# Every field of the config (a new one is fuzzed with values of every type).
FIELDS = [f.name for f in dataclasses.fields(SegregationConfig)]
STRATEGIES = {name: some(NEAR.get(name, anything)) for name in FIELDS}
STRATEGIES["bogus_key"] = anything

configs = st.lists(
    st.sampled_from(sorted(STRATEGIES)), unique=True, max_size=4
).flatmap(lambda names: st.fixed_dictionaries({k: STRATEGIES[k] for k in names}))


@FUZZ
@given(configs)
def test_config_accepts_or_names_the_field(kw):
    ok, cfg = succeeds_or_names(lambda: SegregationConfig.from_kwargs(**kw), kw)
    if not ok:
        return
    # Stored as plain Python values: equal to, and hashed as, its plain spelling.
    values = {f: getattr(cfg, f) for f in FIELDS}
    assert all(plain(v) for v in values.values()), values
    assert "np." not in repr(cfg)
    again = SegregationConfig(**values)
    assert again == cfg and hash(again) == hash(cfg)
    json.dumps(dataclasses.asdict(cfg))
    assert cfg.n_robots == cfg.n_groups * cfg.robots_per_group
    assert 2 * cfg.robot_radius < cfg.r1 < cfg.r2


small_configs = st.fixed_dictionaries(
    {
        "n_groups": st.integers(1, 3),
        "robots_per_group": st.integers(2, 4),
        "n_learners": st.one_of(st.integers(0, 3), st.just("all")),
    },
    optional={
        k: NEAR[k]
        for k in (
            "learner_placement",
            "finished_agents",
            "n_sectors",
            "sensing",
            "observation",
            "scripted_policy",
            "layout",
            "max_neighbors",
            "segregation_sample",
            "policy_params",
        )
    },
)


@FUZZ
@given(small_configs, st.integers(0, 2**16))
def test_valid_small_config_resets_and_steps(kw, seed):
    ok, cfg = succeeds_or_names(lambda: SegregationConfig.from_kwargs(**kw), kw)
    if not ok:
        return
    env = segswarm.parallel_env(cfg)
    obs, _ = env.reset(seed=seed)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    for _ in range(3):
        if env.episode_over:
            break
        obs, *_ = env.step(dict.fromkeys(env.live_agents, cfg.n_sectors))
        assert all(env.observation_space(a).contains(o) for a, o in obs.items())


@FUZZ
@given(st.sampled_from(FIELDS), numpy_scalars)
def test_numpy_scalars_are_stored_as_python_values(name, value):
    ok, cfg = succeeds_or_names(lambda: SegregationConfig(**{name: value}), [name])
    if ok:
        stored = getattr(cfg, name)
        assert plain(stored) and stored == value
        assert not isinstance(value, np.bool_)
