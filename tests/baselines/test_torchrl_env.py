"""The batched torchrl envs: specs, and each world bit for bit a lone env."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402 - after the importorskip

import segswarm  # noqa: E402
from baselines.learners.torchrl_env import SegregationTorchEnv, TeamTorchEnv  # noqa: E402

KW = dict(n_groups=2, robots_per_group=5, max_steps=40)
TEAM = dict(KW, n_learners=2, learner_placement="one-per-group")


def rollout(env, steps, seed):
    env.set_seed(seed)
    torch.manual_seed(seed)
    # The auto-reset path of a collector: step_and_maybe_reset, random actions.
    return env.rollout(steps, break_when_any_done=False)


@pytest.mark.parametrize("cls", [SegregationTorchEnv, TeamTorchEnv])
def test_specs_check(cls):
    env = cls(3, **(TEAM if cls is TeamTorchEnv else KW))
    check_env_specs(env, seed=0)


def test_single_learner_worlds_follow_lone_envs():
    b, steps = 3, 150
    data = rollout(SegregationTorchEnv(b, **KW), steps, seed=11)
    nxt = data["next"]
    assert nxt["done"].sum() >= b  # every world reset at least once
    for w in range(b):
        env = segswarm.parallel_env(**KW)
        obs, _ = env.reset(seed=11 + w)
        ret = 0.0
        for t in range(steps):
            assert np.array_equal(data["observation"][w, t].numpy(), obs["learner_0"])
            act = int(data["action"][w, t])
            obs, rew, term, trunc, info = env.step({"learner_0": act})
            ret += rew["learner_0"]
            done = term["learner_0"] or trunc["learner_0"]
            assert np.array_equal(nxt["observation"][w, t].numpy(), obs["learner_0"])
            assert float(nxt["reward"][w, t]) == np.float32(rew["learner_0"])
            assert bool(nxt["done"][w, t]) == done
            assert bool(nxt["terminated"][w, t]) == term["learner_0"]
            assert int(nxt["outcome"][w, t]) == info["learner_0"]["outcome"]
            assert float(nxt["episode_reward"][w, t]) == pytest.approx(ret)
            if done:
                obs, _ = env.reset()
                ret = 0.0


def test_team_worlds_follow_lone_stay_envs():
    b, steps = 3, 150
    data = rollout(TeamTorchEnv(b, **TEAM), steps, seed=5)
    lrn, nxt = data["learner"], data["next"]
    staggered = 0
    for w in range(b):
        env = segswarm.parallel_env(**TEAM, finished_agents="stay")
        agents = env.possible_agents
        obs, _ = env.reset(seed=5 + w)
        active = np.ones(2, dtype=bool)
        for t in range(steps):
            got = lrn["observation"][w, t].numpy()
            assert np.array_equal(got, np.stack([obs[a] for a in agents]))
            assert np.array_equal(data["state"][w, t].numpy(), env.state().ravel())
            assert lrn["active"][w, t].numpy().tolist() == active.tolist()
            act = lrn["action"][w, t].numpy()
            live = env.live_agents
            staggered += 0 < len(live) < len(agents)
            obs, rew, term, trunc, info = env.step(
                {a: int(act[i]) for i, a in enumerate(agents) if a in live}
            )
            n = nxt["learner"]
            row = {
                "observation": np.stack([obs[a] for a in agents]),
                "reward": np.array([rew[a] for a in agents], np.float32),
                "terminated": np.array([term[a] for a in agents]) & active,
                "truncated": np.array([trunc[a] for a in agents]) & active,
                "outcome": np.array([info[a]["outcome"] for a in agents]),
            }
            for key, want in row.items():
                assert np.array_equal(n[key][w, t].numpy(), want), (key, t)
            assert np.array_equal(nxt["state"][w, t].numpy(), env.state().ravel())
            over = env.episode_over
            assert bool(nxt["done"][w, t]) == over
            active = np.array([info[a]["active"] for a in agents], bool)
            active &= ~np.array([term[a] or trunc[a] for a in agents])
            assert n["active"][w, t].numpy().tolist() == (active & ~over).tolist()
            if over:
                obs, _ = env.reset()
                active = np.ones(2, dtype=bool)
    assert nxt["done"].sum() >= b and staggered


def test_team_env_with_one_learner_keeps_a_learner_axis():
    data = rollout(TeamTorchEnv(2, **KW), 5, seed=0)
    assert data["learner", "observation"].shape == (2, 5, 1, 16)
    assert data["learner", "action"].shape == (2, 5, 1)


def test_reset_options_build_every_world():
    env = TeamTorchEnv(2, **TEAM)
    pos = np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)
    pos[0] = (0.0, 0.0)  # learner_0 alone: lost at its first step
    pos[5:10] = [(10.0 + 0.4 * i, 0.0) for i in range(5)]
    env.set_reset_options({"positions": pos, "learner_robots": [0, 6]})
    data = rollout(env, 2, seed=0)
    assert data["learner", "active"][:, 0].tolist() == [[True, True]] * 2
    assert data["next", "learner", "terminated"][:, 0].tolist() == [[True, False]] * 2
    assert data["learner", "active"][:, 1].tolist() == [[False, True]] * 2
