"""The batched vector env: same trajectories as separate envs, auto-reset, API."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import segswarm
from segswarm.vector import SegregationVectorEnv

KW = dict(n_groups=3, robots_per_group=5, max_steps=60)


@pytest.mark.parametrize(
    ("policy", "params"),
    [("fl-orca", {}), ("fl-orca", {"variant": "paper"}), ("goal-orca", {})],
)
def test_batched_equals_separate_envs(policy, params):
    b = 4
    kw = dict(scripted_policy=policy, policy_params=params, **KW)
    venv = SegregationVectorEnv(b, **kw)
    solo = [segswarm.parallel_env(**kw) for _ in range(b)]
    obs, _ = venv.reset(seed=10)
    solo_obs = [e.reset(seed=10 + i)[0]["learner_0"] for i, e in enumerate(solo)]
    assert np.array_equal(obs, np.stack(solo_obs))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(150):
        acts = rng.integers(0, 9, size=b)
        obs, rew, term, trunc, infos = venv.step(acts)
        for i, e in enumerate(solo):
            o, r, te, tr, info = e.step({"learner_0": acts[i]})
            done = te["learner_0"] or tr["learner_0"]
            assert rew[i] == r["learner_0"] and term[i] == te["learner_0"]
            assert trunc[i] == tr["learner_0"]
            if done:
                resets += 1
                assert np.array_equal(infos["final_obs"][i], o["learner_0"])
                assert infos["final_info"]["outcome"][i] == info["learner_0"]["outcome"]
                o, info = e.reset()
            assert np.array_equal(obs[i], o["learner_0"])
            assert np.array_equal(venv.envs[i].positions, e.positions)
            assert infos["robot_index"][i] == info["learner_0"]["robot_index"]
    assert resets >= 4  # auto-reset really happened


def test_make_vec_and_spaces():
    venv = gymnasium.make_vec(
        "segswarm/Segregation-v1",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        **KW,
    )
    obs, infos = venv.reset(seed=0)
    assert obs.shape == (3, 16) and venv.action_space.shape == (3,)
    assert set(infos) >= {"outcome", "_outcome", "distance_to_goal"}
    obs, *_ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)


def test_bad_inputs():
    with pytest.raises(ValueError, match="num_envs"):
        SegregationVectorEnv(0)
    with pytest.raises(ValueError, match="finished_agents='stay'"):
        SegregationVectorEnv(2, n_learners=2)
    with pytest.raises(ValueError, match="n_learners >= 1"):
        SegregationVectorEnv(2, n_learners=0)
    venv = SegregationVectorEnv(2, **KW)
    venv.reset(seed=1)
    with pytest.raises(ValueError, match="one entry per world"):
        venv.step([1, 2, 3])
    with pytest.raises(ValueError, match=r"actions\[1\] must be in \[0, 9\): got 99"):
        venv.step([1, 99])
    obs, *_ = venv.step([1, 2])  # still usable
    assert obs.shape == (2, 16)


class _PairsPolicy:
    """A test policy that reads every part of the Neighbors contract."""

    name = "pairs-test"
    config_cls = segswarm.policies.GoalOrcaConfig

    def __init__(self, config=None):
        self.config = config

    def reset(self, n_robots):
        pass

    def reset_rows(self, rows):
        pass

    def preferred(self, view):
        from segswarm.policies.base import clip_norm, goal_directions

        n = view.positions.shape[0]
        pairs = view.neighbors.pairs
        push = np.zeros((n, 2))
        np.add.at(push, pairs.i, -pairs.offset)
        # around() queried in reverse order must give the same counts.
        around = view.neighbors.around(np.arange(n)[::-1])
        count = np.bincount(around.i, minlength=n)
        assert count.tolist() == np.bincount(pairs.i, minlength=n).tolist()
        unit, _ = goal_directions(view)
        return view.speed * clip_norm(unit + 0.3 * push / np.maximum(count, 1)[:, None])

    def avoid(self, view, pref):
        return pref


def test_batched_neighbours_answer_pairs_and_around_per_world(monkeypatch):
    # Worlds overlap in space: a policy reading pairs across worlds would
    # move them differently from lone envs.
    monkeypatch.setitem(segswarm.policies.POLICIES, "pairs-test", _PairsPolicy)
    kw = dict(scripted_policy="pairs-test", n_groups=2, robots_per_group=4)
    venv = SegregationVectorEnv(3, **kw)
    solo = [segswarm.parallel_env(**kw) for _ in range(3)]
    venv.reset(seed=5)
    for i, e in enumerate(solo):
        e.reset(seed=5 + i)
    for _ in range(20):
        venv.step(np.full(3, 8))
        for e in solo:
            e.step({"learner_0": 8})
            if e.episode_over:  # the vector env resets in the same step
                e.reset()
        for i, e in enumerate(solo):
            np.testing.assert_array_equal(venv.envs[i].positions, e.positions)


@pytest.mark.parametrize(
    ("seed", "match"),
    [
        (
            1.5,
            r"seed must be a non-negative int, None, or a sequence of 2 of them: "
            r"got float 1\.5",
        ),
        ("ab", "got str 'ab'"),
        ([1], "got 1 seeds"),
        ([1, -1], r"seed\[1\] must be a non-negative int or None: got -1"),
        ([True, 1], r"seed\[0\] must be a non-negative int or None: got True"),
        (True, "seed must be a non-negative int or None: got True"),
        (np.array([[1, 2]]), "got ndarray"),
    ],
)
def test_bad_vector_seeds_name_the_seed(seed, match):
    venv = SegregationVectorEnv(2, **KW)
    with pytest.raises(ValueError, match=match):
        venv.reset(seed=seed)


@pytest.mark.parametrize("seed", [3, np.int64(3), [3, 4], (3, 4), np.array([3, 4])])
def test_vector_seeds_of_every_spelling(seed):
    venv = SegregationVectorEnv(2, **KW)
    venv.reset(seed=seed)
    assert [e.np_random_seed for e in venv.envs] == [3, 4]


def test_failed_vector_reset_changes_no_world():
    venv = SegregationVectorEnv(2, **KW)
    venv.reset(seed=0)
    venv.step([8, 8])
    before = [(e.state(), e.np_random.bit_generator.state) for e in venv.envs]
    # World 0 draws its scene from its own generator, then world 1's seed fails.
    with pytest.raises(ValueError, match=r"seed\[1\]"):
        venv.reset(seed=[None, -1])
    for e, (state, rng) in zip(venv.envs, before, strict=True):
        np.testing.assert_array_equal(e.state(), state)
        assert e.step_count == 1 and e.np_random.bit_generator.state == rng
    venv.step([8, 8])
    assert all(e.step_count == 2 for e in venv.envs)


@pytest.mark.parametrize(
    ("actions", "exc", "match"),
    [
        (
            np.array([[1], [2]]),
            ValueError,
            r"shape \(2,\) of ints in \[0, 9\), got "
            r"shape \(2, 1\)",
        ),
        ([[1], [1, 2]], TypeError, r"actions must be an array of shape \(2,\)"),
        ({"learner_0": 1}, TypeError, "got dict"),
        (np.array([1.5, 2.0]), ValueError, r"actions\[0\] must be an int"),
        (np.array([True, False]), TypeError, r"actions\[0\] .* not a bool"),
        (["a", "b"], TypeError, r"actions\[0\] must be an int in \[0, 9\)"),
        ([1, None], TypeError, r"actions\[1\]"),
    ],
)
def test_bad_vector_actions_change_nothing(actions, exc, match):
    venv = SegregationVectorEnv(2, **KW)
    venv.reset(seed=0)
    state = [e.state() for e in venv.envs]
    with pytest.raises(exc, match=match):
        venv.step(actions)
    for e, s in zip(venv.envs, state, strict=True):
        np.testing.assert_array_equal(e.state(), s)
    venv.step(np.array([1, 2], dtype=np.uint8))


TEAMS = [
    dict(n_learners=2, learner_placement="one-per-group"),
    dict(n_learners=3),
    dict(n_learners="all", robots_per_group=2),  # no robot scripted at the start
    dict(n_learners=1),  # "stay" with one learner: the single-learner layout
]


def _same_infos(batched, i, info, agents, rows):
    for key in info[agents[0]]:
        want = rows({a: info[a][key] for a in agents})
        assert np.array_equal(batched[key][i], want), key


@pytest.mark.parametrize("team", TEAMS, ids=lambda t: f"k={t['n_learners']}")
def test_team_worlds_equal_lone_stay_envs(team):
    b = 3
    kw = {**KW, "finished_agents": "stay", **team}
    venv = SegregationVectorEnv(b, **kw)
    solo = [segswarm.parallel_env(**kw) for _ in range(b)]
    k = venv.num_learners
    agents = solo[0].possible_agents

    def rows(d):  # a lone env's per-agent dict as the vector env's row
        return np.stack([d[a] for a in agents]) if k > 1 else d[agents[0]]

    obs, infos = venv.reset(seed=4)
    solo_obs = [e.reset(seed=4 + i)[0] for i, e in enumerate(solo)]
    assert np.array_equal(obs, np.stack([rows(o) for o in solo_obs]))
    assert venv.observation_space.shape == obs.shape
    assert infos["active"].shape == ((b, k) if k > 1 else (b,))
    rng = np.random.default_rng(1)
    resets = staggered = 0
    for _ in range(120):
        acts = rng.integers(0, 9, size=(b, k) if k > 1 else b)
        obs, rew, term, trunc, infos = venv.step(acts)
        for i, e in enumerate(solo):
            mine = acts[i] if k > 1 else [acts[i]]
            live = e.live_agents
            staggered += 0 < len(live) < len(agents)
            o, r, te, tr, info = e.step(
                {a: int(mine[j]) for j, a in enumerate(agents) if a in live}
            )
            assert np.array_equal(rew[i], rows(r))
            assert np.array_equal(term[i], rows(te))
            assert np.array_equal(trunc[i], rows(tr))
            if e.episode_over:
                resets += 1
                assert np.array_equal(infos["final_obs"][i], rows(o))
                assert np.array_equal(infos["final_state"][i], e.state())
                _same_infos(infos["final_info"], i, info, agents, rows)
                o, info = e.reset()
            _same_infos(infos, i, info, agents, rows)
            assert np.array_equal(obs[i], rows(o))
        assert np.array_equal(venv.state(), np.stack([e.state() for e in solo]))
    assert resets >= 3
    if k > 1:
        assert staggered, "some learner must finish before its teammates"


def test_team_actions_need_one_per_learner():
    venv = SegregationVectorEnv(2, **KW, n_learners=2, finished_agents="stay")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(worlds, learners\) = \(2, 2\)"):
        venv.step([1, 2])
    assert venv.action_space.shape == (2, 2)
