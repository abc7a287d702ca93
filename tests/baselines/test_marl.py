"""Multi-agent baselines: masks and targets on constructed episodes, smoke runs.

The constructed scene makes learner_0 lost at its first step while learner_1 keeps
going: nothing learner_0 "does" afterwards may reach a loss or a target.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.marl_common import (  # noqa: E402 - after the importorskip
    Team,
    TeamRollout,
    evaluate_scripted,
    evaluate_team,
    make_team_env,
    masked_gae,
    per_learner,
    q_targets,
    scripted_outcomes,
    summarise_team,
)
from baselines.marl_ppo import MARLPPOConfig  # noqa: E402
from baselines.marl_ppo import train as train_ppo  # noqa: E402
from baselines.marl_value import (  # noqa: E402
    MARLValueConfig,
    _StateMixer,
    load_policy,
    td_loss,
)
from baselines.marl_value import train as train_value  # noqa: E402
from segswarm.env import LOST, SUCCESS  # noqa: E402


def scene():
    pos = np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)
    pos[0] = (0.0, 0.0)  # learner_0: no mate within r2 -> lost at step 1
    pos[5:10] = [(10.0 + 0.4 * i, 0.0) for i in range(5)]  # learner_1's group
    return {"positions": pos, "learner_robots": [0, 6]}


@pytest.fixture(scope="module")
def staggered():
    env = make_team_env(Team.parse("5x2/k2/one-per-group"), max_steps=6)
    roll = TeamRollout(env, seed=0, options=scene())
    data = roll.collect(9, lambda obs, state: np.array([3, 8]))
    return data, roll


def test_team_names_round_trip_and_validate():
    assert Team.parse("10x3/k3/one-group").name == "10x3/k3/one-group"
    assert Team.parse("5x2/k2").placement == "one-per-group"
    with pytest.raises(ValueError, match="placement"):
        Team.parse("5x2/k2/everywhere")
    with pytest.raises(ValueError, match="learners"):
        Team.parse("5x2/k11")
    with pytest.raises(ValueError, match="algo"):
        MARLValueConfig(algo="coma")
    with pytest.raises(ValueError, match="clip_epsilon"):
        MARLPPOConfig(clip_epsilon=1.5)


def test_rollout_masks_a_learner_after_it_finishes(staggered):
    data, roll = staggered
    active, nxt = data["active"], data["next"]
    # Episode 1: rows 0-5 (max_steps=6); episode 2 starts at row 6, same scene.
    assert active[:, 0].tolist() == [
        True,
        False,
        False,
        False,
        False,
        False,
        True,
        False,
        False,
    ]
    assert active[:6, 1].all() and active[6:, 1].all()
    assert nxt["terminated"][0, 0] and nxt["reward"][0, 0] == -1.0
    assert torch.all(nxt["reward"][1:6, 0] == 0)
    assert not nxt["active"][0, 0]
    # learner_1 is truncated at max_steps: not terminated, so it will bootstrap.
    assert nxt["truncated"][5, 1] and not nxt["terminated"][5, 1]
    assert nxt["done"].tolist() == [False] * 5 + [True] + [False] * 3
    assert not nxt["active"][5].any(), "nobody acts past the episode's end"
    assert roll.episodes[0]["outcomes"][0] == LOST


def test_q_targets_stop_at_each_learners_end():
    reward = torch.tensor([[-1.0, 0.001], [0.0, 0.001], [0.0, 1.0]])
    terminated = torch.tensor([[True, False], [True, False], [True, True]])
    active = torch.tensor([[True, True], [False, True], [False, True]])
    nv = torch.tensor([[5.0, 2.0], [7.0, 3.0], [9.0, 4.0]])
    g = 0.5
    ind = q_targets(reward, terminated, active, nv, g)
    assert ind[0].tolist() == pytest.approx([-1.0, 0.001 + 0.5 * 2.0], abs=1e-6)
    assert ind[1, 1] == pytest.approx(0.001 + 0.5 * 3.0, abs=1e-6)
    assert ind[2, 1] == pytest.approx(1.0)
    # VDN: team reward of the active learners + the sum of those that go on.
    vdn = q_targets(reward, terminated, active, nv, g, mixer=lambda v: v.sum(-1))
    assert vdn.tolist() == pytest.approx(
        [-0.999 + 0.5 * 2.0, 0.001 + 0.5 * 3.0, 1.0], abs=1e-6
    )
    # A mixer with a bias must not bootstrap when nobody goes on (row 2).
    biased = q_targets(
        reward, terminated, active, nv, g, mixer=lambda v: v.sum(-1) + 100
    )
    assert biased[2] == pytest.approx(1.0)
    assert biased[0] == pytest.approx(-0.999 + 0.5 * 102.0, abs=1e-5)


def test_masked_gae_matches_hand_returns_and_does_not_cross_episodes():
    # Two learners, two episodes in one batch: rows 0-2, then 3-4 (batch cut).
    g, lam = 0.9, 1.0
    reward = np.array([[1, 1], [0, 1], [0, 2], [3, 4], [5, 6]], np.float32)
    active = np.array([[1, 1], [0, 1], [0, 1], [1, 1], [1, 1]], bool)
    term = np.array([[1, 0], [0, 0], [0, 1], [0, 0], [0, 0]], bool)
    nact = np.array([[0, 1], [0, 1], [0, 0], [1, 1], [1, 1]], bool)
    value = np.zeros((5, 2), np.float32)
    nval = np.zeros((5, 2), np.float32)  # V(next) = V(row t + 1) = 0 ...
    nval[4] = 10.0  # ... except past the batch cut, where it bootstraps
    adv, ret = masked_gae(reward, value, nval, term, active, nact, g, lam)
    assert ret[:, 0].tolist() == pytest.approx(
        [1.0, 0.0, 0.0, 3 + g * (5 + g * 10), 5 + g * 10]
    )
    assert ret[:, 1].tolist() == pytest.approx(
        [1 + g * (1 + g * 2), 1 + g * 2, 2.0, 4 + g * (6 + g * 10), 6 + g * 10]
    )
    assert np.all(adv[~active] == 0)
    # lam = 0: one-step TD errors.
    adv0, _ = masked_gae(reward, value, nval, term, active, nact, g, 0.0)
    assert adv0[1, 1] == pytest.approx(1.0) and adv0[4, 1] == pytest.approx(6 + g * 10)


@pytest.mark.parametrize("algo", ["iql", "vdn", "qmix", "qmix+active"])
def test_td_loss_ignores_everything_a_finished_learner_reports(staggered, algo):
    data, _ = staggered
    torch.manual_seed(0)
    from baselines.ddqn import build_qnet

    qnet = build_qnet(16, 9, [16], "symlog")
    tq = build_qnet(16, 9, [16], "symlog")
    s_dim = data["state"].shape[-1]
    mixer = tmixer = None
    if algo == "vdn":
        from baselines.marl_value import _SumMixer

        mixer, tmixer = _SumMixer(2), _SumMixer(2)
    elif algo.startswith("qmix"):
        extra = 2 if algo == "qmix+active" else 0
        mixer = _StateMixer(s_dim + extra, 2, 8)
        tmixer = _StateMixer(s_dim + extra, 2, 8)
    flags = algo == "qmix+active"
    batch = data[data["active"].any(-1)]
    base = td_loss(batch, qnet, tq, mixer, tmixer, 0.99, with_active=flags)
    junk = batch.clone()
    off = ~junk["active"][:, 0]
    junk["observation"][off, 0] = 50.0
    junk["next", "observation"][off, 0] = -50.0
    junk["action"][off, 0] = 7
    junk["next", "reward"][off, 0] = 123.0
    assert off.any()
    after = td_loss(junk, qnet, tq, mixer, tmixer, 0.99, with_active=flags)
    assert float(after) == pytest.approx(float(base))


def test_scripted_rules_agree_with_the_env_on_learners():
    team = Team.parse("5x2/k2/one-per-group")
    env = make_team_env(team, max_steps=300)
    rng = np.random.default_rng(1)
    checked = 0
    for ep in range(4):
        env.reset(seed=ep)
        robots = env.learner_robots
        while env.agents:
            live = env.live_agents
            running = np.array([a in live for a in env.possible_agents])
            _, _, _, trunc, info = env.step({a: int(rng.integers(9)) for a in live})
            mine = scripted_outcomes(env, robots, running)
            for j, a in enumerate(env.possible_agents):
                if running[j] and not trunc[a]:
                    assert mine[j] == info[a]["outcome"], (ep, a)
                    checked += 1
    assert checked > 20


def test_scripted_swarm_reaches_goals_on_the_same_scenes():
    team = Team.parse("5x2/k2/one-per-group")
    s = summarise_team(evaluate_scripted(team, 3, seed=0))
    assert s["learner_episodes"] == 6
    assert s["success"] >= 5 and s["mean_contacts"] <= 1


def _tiny_value(algo, out=""):
    return MARLValueConfig(
        algo=algo,
        total_frames=300,
        init_random_frames=100,
        frames_per_batch=50,
        updates_per_batch=3,
        batch_size=16,
        eval_episodes=1,
        progress=False,
        tensorboard=False,
        seed=2,
        out=out,
    )


@pytest.mark.parametrize("algo", ["iql", "vdn", "qmix"])
def test_value_methods_train_save_and_act(algo, tmp_path):
    ckpt = train_value(_tiny_value(algo, str(tmp_path)))
    assert ckpt["frames"] == 300 and ckpt["updates"] > 0
    assert "eval/success_rate" in ckpt["final_eval"]
    policy = load_policy(tmp_path / "checkpoint.pt")
    act = policy(np.zeros((2, 16), np.float32))
    assert act.shape == (2,) and set(act.tolist()) <= set(range(9))
    names = {
        line.split(",")[1]
        for line in (tmp_path / "metrics.csv").read_text().split()[1:]
    }
    assert {"train/loss", "time/fps"} <= names


def test_value_training_is_deterministic():
    a = train_value(_tiny_value("qmix"))
    b = train_value(_tiny_value("qmix"))
    for k, v in a["state_dict"].items():
        assert torch.equal(v, b["state_dict"][k])


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_ppo_methods_train_save_and_act(algo, tmp_path):
    cfg = MARLPPOConfig(
        algo=algo,
        total_frames=400,
        frames_per_batch=200,
        epochs=2,
        minibatch_size=64,
        eval_episodes=1,
        progress=False,
        tensorboard=False,
        seed=1,
        out=str(tmp_path),
    )
    ckpt = train_ppo(cfg)
    assert ckpt["frames"] == 400 and ckpt["updates"] == 2
    again = train_ppo(MARLPPOConfig(**{**cfg.__dict__, "out": ""}))
    for k, v in ckpt["state_dict"].items():
        assert torch.equal(v, again["state_dict"][k])
    policy = load_policy(tmp_path / "checkpoint.pt")
    s = summarise_team(evaluate_team(policy, Team.parse("5x2/k2"), 2, seed=0))
    assert s["learner_episodes"] == 4
    assert (
        sum(s[k] for k in ("success", "collision", "lost", "captured", "timeout")) == 4
    )


def test_goal_seeking_team_is_scored_per_learner():
    # "Straight to the goal" for every seat: each learner's outcome is counted once.
    s = summarise_team(
        evaluate_team(per_learner(lambda o: 8), Team.parse("5x2/k2"), 3, seed=0)
    )
    assert s["learner_episodes"] == 6
    assert 0 <= s["success"] <= 6
    assert s["success_rate"] == pytest.approx(s["success"] / 6)
    assert math.isfinite(s["mean_segregated"])
    assert SUCCESS == 1


def test_collision_partners_are_learners_when_learners_charge_each_other():
    from baselines.marl_collisions import collision_partners

    # Two learners of one group side by side, driving into each other; a mate
    # nearby so neither is lost first.
    pos = np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)
    pos[0], pos[1], pos[2] = (0.0, 0.0), (0.3, 0.0), (0.0, 0.8)

    def charge(obs):
        return np.array([4, 0])  # sector 4's centre points to +x, sector 0's to -x

    counts = collision_partners(
        charge,
        Team.parse("5x2/k2/one-group"),
        1,
        options={"positions": pos, "learner_robots": [0, 1]},
    )
    assert counts == {"learner": 2, "scripted": 0, "episodes": 1}
