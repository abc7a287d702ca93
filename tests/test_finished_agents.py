"""Learners finishing at different steps: PettingZoo's "leave" and fixed-count "stay".

A constructed scene makes learner_0 lost at its first step while learner_1 goes on
with its group; the two modes must then differ only in what the dicts report.
"""

from __future__ import annotations

import numpy as np
import pytest

import segswarm
from segswarm.env import LOST

GOAL_ACTION = 8


def far(n):
    return np.stack([60.0 + 5.0 * np.arange(n), np.full(n, -60.0)], axis=1)


def cluster(centre, count, pitch=0.4):
    return np.array([(centre[0] + pitch * i, centre[1]) for i in range(count)])


def scene():
    pos = far(10)
    pos[0] = (0.0, 0.0)  # learner_0: no mate within r2, lost at once
    pos[5:10] = cluster((10.0, 0.0), 5)  # learner_1 sits in this group
    return {"positions": pos, "learner_robots": [0, 6]}


def run(mode, steps=60):
    env = segswarm.parallel_env(
        n_groups=2, robots_per_group=5, n_learners=2, max_steps=40, finished_agents=mode
    )
    env.reset(seed=0, options=scene())
    out = []
    for _ in range(steps):
        acts = {"learner_0": 3, "learner_1": GOAL_ACTION}
        res = env.step({a: acts[a] for a in env.agents})
        out.append((res, list(env.agents), env.positions.copy()))
        if not env.agents:
            break
    return env, out


def test_invalid_mode_names_the_field():
    with pytest.raises(ValueError, match="finished_agents"):
        segswarm.SegregationConfig(finished_agents="freeze")


def test_leave_removes_the_finished_learner():
    _, out = run("leave")
    (obs, rew, term, _, info), agents, _ = out[0]
    assert info["learner_0"]["outcome"] == LOST and term["learner_0"]
    assert rew["learner_0"] == -1.0
    assert agents == ["learner_1"]
    (obs, rew, term, _, info), _, _ = out[1]
    assert set(obs) == set(rew) == set(term) == set(info) == {"learner_1"}


def test_stay_freezes_the_finished_learner():
    env, out = run("stay")
    (obs0, rew0, _, _, info0), agents, _ = out[0]
    assert agents == env.possible_agents
    assert info0["learner_0"]["outcome"] == LOST and rew0["learner_0"] == -1.0
    assert info0["learner_0"]["active"] == 1 and info0["learner_1"]["active"] == 1
    for (obs, rew, term, trunc, info), _agents, _ in out[1:]:
        assert set(obs) == set(env.possible_agents)
        np.testing.assert_array_equal(obs["learner_0"], obs0["learner_0"])
        assert rew["learner_0"] == 0.0
        assert term["learner_0"] and not trunc["learner_0"]
        assert info["learner_0"]["active"] == 0
        assert info["learner_0"]["outcome"] == LOST
        assert info["learner_1"]["active"] == 1
    # learner_1 finishes last (at the latest at max_steps); then the episode is over.
    (_, _, term, trunc, info), agents, _ = out[-1]
    assert term["learner_1"] or trunc["learner_1"]
    assert agents == [] and env.episode_over
    assert env.live_agents == []


def test_stay_keeps_swarm_wide_infos_current():
    _, out = run("stay")
    for (_, _, _, _, info), _, _ in out[1:]:
        frozen, live = info["learner_0"], info["learner_1"]
        for key in ("swarm_segregated", "collisions_so_far"):
            assert frozen[key] == live[key]


def test_stay_is_parallel_only():
    with pytest.raises(ValueError, match="parallel API only"):
        segswarm.env(n_learners=2, finished_agents="stay")


def test_stay_still_requires_live_actions_and_ignores_frozen_ones():
    env = segswarm.parallel_env(
        n_groups=2, robots_per_group=5, n_learners=2, finished_agents="stay"
    )
    env.reset(seed=0, options=scene())
    env.step({"learner_0": 3, "learner_1": GOAL_ACTION})
    assert env.live_agents == ["learner_1"]
    with pytest.raises(ValueError, match="missing action"):
        env.step({"learner_0": 3})
    env.step({"learner_0": 5, "learner_1": GOAL_ACTION})  # learner_0's 5 is ignored
    env.step({"learner_1": GOAL_ACTION})  # and may be left out
    assert env.step_count == 3


def test_both_modes_give_the_same_trajectory():
    _, leave = run("leave")
    _, stay = run("stay")
    assert len(leave) == len(stay)
    for (lres, _, lpos), (sres, _, spos) in zip(leave, stay, strict=True):
        np.testing.assert_array_equal(lpos, spos)
        for a in lres[1]:  # every learner the leave mode reports agrees
            assert lres[1][a] == sres[1][a]
            np.testing.assert_array_equal(lres[0][a], sres[0][a])


torchrl = pytest.importorskip("torchrl")


def wrapped(mode, seed=0):
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    return PettingZooWrapper(
        segswarm.parallel_env(
            n_groups=2,
            robots_per_group=5,
            n_learners=4,
            learner_placement="one-per-group",
            max_steps=60,
            finished_agents=mode,
        ),
        use_mask=True,
        done_on_any=False,
        return_state=True,
        categorical_actions=True,
        seed=seed,
    )


@pytest.mark.parametrize("mode", ["leave", "stay"])
def test_torchrl_wrapper_specs_and_staggered_finishes(mode):
    import torch
    from torchrl.envs.utils import check_env_specs

    env = wrapped(mode)
    check_env_specs(env, seed=0)
    torch.manual_seed(0)
    td = env.rollout(200, break_when_any_done=False, break_when_all_done=True)
    done = td["next", "learner", "done"].squeeze(-1)  # (T, 4)
    first = done.float().argmax(0)  # each learner's finishing step
    assert done[-1].all(), "the rollout ends when every learner is done"
    assert len(set(first.tolist())) > 1, "learners must finish at different steps"
    state = td["state"]
    assert state.shape[-2:] == (10, 6)
    reward = td["next", "learner", "reward"].squeeze(-1)
    for i, t in enumerate(first.tolist()):
        # The finishing step's reward is terminal (+-1) or a timeout's shaping.
        assert done[t:, i].all() and not done[:t, i].any()
        assert torch.all(reward[t + 1 :, i] == 0), "no reward after finishing"
        if mode == "leave":
            mask = td["next", "learner", "mask"].squeeze(-1)
            assert mask[:t, i].all() and not mask[t:, i].any()
            obs = td["next", "learner", "observation"][t + 1 :, i]
            assert torch.all(obs == 0)
        else:
            active = td["next", "learner", "info", "active"].squeeze(-1)
            assert active[: t + 1, i].all() and not active[t + 1 :, i].any()
            obs = td["next", "learner", "observation"]
            assert torch.all(obs[t + 1 :, i] == obs[t, i]), "frozen observation"
