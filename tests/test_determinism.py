"""Same seed, same trajectory, bit for bit; pickling mid-episode changes nothing."""

from __future__ import annotations

import pickle

import numpy as np

import segswarm


def rollout(env, seed, steps, action_seed):
    rng = np.random.default_rng(action_seed)
    trace = []
    obs, infos = env.reset(seed=seed)
    trace.append((obs, infos))
    for _ in range(steps):
        if env.episode_over:
            obs, infos = env.reset()
            trace.append((obs, infos))
            continue
        acts = {a: int(rng.integers(9)) for a in env.agents}
        out = env.step(acts)
        trace.append((*out, env.positions.tobytes()))
    return trace


def test_same_seed_same_500_steps():
    kw = dict(n_groups=3, robots_per_group=5, n_learners=2, max_steps=120)
    a = rollout(segswarm.parallel_env(**kw), 7, 500, 1)
    b = rollout(segswarm.parallel_env(**kw), 7, 500, 1)
    assert len(a) == len(b) == 501
    for x, y in zip(a, b, strict=True):
        assert _equal(x, y)


def test_different_seeds_differ():
    kw = dict(n_groups=2, robots_per_group=5)
    a = rollout(segswarm.parallel_env(**kw), 1, 5, 0)
    b = rollout(segswarm.parallel_env(**kw), 2, 5, 0)
    assert not _equal(a[0], b[0])


def test_pickle_round_trip_rolls_out_identically():
    env = segswarm.parallel_env(n_groups=3, robots_per_group=5, n_learners=2)
    env.reset(seed=3)
    for _ in range(25):
        env.step(dict.fromkeys(env.agents, 8))
    assert env.agents == ["learner_0", "learner_1"]  # mid-episode, both acting
    clone = pickle.loads(pickle.dumps(env))
    assert clone.step_count == 25 and np.array_equal(clone.state(), env.state())
    rng1, rng2 = np.random.default_rng(5), np.random.default_rng(5)
    compared = 0
    while not env.episode_over and compared < 80:
        o1 = env.step({a: int(rng1.integers(9)) for a in env.agents})
        o2 = clone.step({a: int(rng2.integers(9)) for a in clone.agents})
        assert _equal(o1, o2)
        assert np.array_equal(env.positions, clone.positions)
        assert np.array_equal(env.state(), clone.state())
        compared += 1
    # This seed's episode runs on for 40 more steps, all compared.
    assert compared == 40
    assert env.episode_over and clone.episode_over


def _equal(x, y):
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(_equal(x[k], y[k]) for k in x)
    if isinstance(x, (tuple, list)):
        return len(x) == len(y) and all(_equal(a, b) for a, b in zip(x, y, strict=True))
    if isinstance(x, np.ndarray):
        return x.dtype == y.dtype and np.array_equal(x, y)
    return type(x) is type(y) and x == y
