"""Networks, checkpoint files and the policies rebuilt from them."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.learners import nets  # noqa: E402 - after the importorskip


def ddqn_ckpt(seed=0, hidden="8,8"):
    torch.manual_seed(seed)
    qnet = nets.build_qnet(16, 9, nets.parse_hidden(hidden), "symlog")
    cfg = {"hidden": hidden, "obs_transform": "symlog", "observation": "paper"}
    return {
        "format": nets.DDQN_FORMAT,
        "config": cfg,
        "obs_size": 16,
        "n_actions": 9,
        "state_dict": nets.detached(qnet),
    }, qnet


def test_symlog_squashes_counts_symmetrically():
    x = torch.tensor([-199.0, -1.0, 0.0, 1.0, 199.0])
    y = nets.SymLog()(x)
    assert y.tolist() == pytest.approx(
        [-np.log(200), -np.log(2), 0, np.log(2), np.log(200)]
    )


def test_qnet_layout_follows_the_hidden_sizes():
    net = nets.build_qnet(16, 9, nets.parse_hidden("32, 8,"), "none")
    linear = [m for m in net if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linear] == [
        (16, 32),
        (32, 8),
        (8, 9),
    ]
    assert isinstance(net[0], torch.nn.Identity)
    assert isinstance(nets.build_qnet(16, 9, [], "symlog")[0], nets.SymLog)
    with pytest.raises(ValueError, match="obs_transform"):
        nets.build_qnet(16, 9, [8], "log")


def test_checkpoint_round_trip_and_greedy_policy(tmp_path):
    ckpt, qnet = ddqn_ckpt()
    path = nets.save_checkpoint(ckpt, tmp_path / "sub" / "c.pt")
    assert not list(path.parent.glob("*.tmp"))
    raw = torch.load(path, weights_only=True)  # plain tensors and primitives
    assert raw["config"] == ckpt["config"]
    policy = nets.load_policy(path)
    obs = np.random.default_rng(0).integers(-4, 5, size=(32, 16)).astype(np.float32)
    with torch.no_grad():
        want = qnet(torch.from_numpy(obs)).argmax(-1).tolist()
    assert [policy(o) for o in obs] == want
    assert policy.observation == "paper"


def test_a_checkpoint_of_the_other_kind_is_refused():
    ckpt, _ = ddqn_ckpt()
    with pytest.raises(ValueError, match="segswarm-marl-v1"):
        nets.team_policy_from_checkpoint(ckpt)
    with pytest.raises(ValueError, match="segswarm-ddqn-v1"):
        nets.policy_from_checkpoint({**ckpt, "format": "other"})


def team_ckpt(mode):
    ckpt, _ = ddqn_ckpt(seed=1)
    return {
        **ckpt,
        "format": nets.MARL_FORMAT,
        "hidden": "8,8",
        "obs_transform": "symlog",
        "eval_mode": mode,
    }


def test_team_policy_greedy_or_sampled_with_its_own_seed():
    obs = np.random.default_rng(1).integers(-3, 4, size=(4, 16)).astype(np.float32)
    greedy = nets.team_policy_from_checkpoint(team_ckpt("greedy"))
    assert greedy.mode == "greedy" and greedy(obs).shape == (4,)
    sample = nets.team_policy_from_checkpoint(team_ckpt("sample"), seed=5)
    first = [sample(obs).tolist() for _ in range(5)]
    sample.reseed(5)
    assert [sample(obs).tolist() for _ in range(5)] == first
    assert nets.team_policy_from_checkpoint(
        team_ckpt("sample"), mode="greedy"
    ).mode == ("greedy")
    with pytest.raises(ValueError, match="mode"):
        nets.TeamGreedyPolicy(torch.nn.Identity(), mode="boltzmann")


class Opaque:
    """Any pickled class: not something a checkpoint holds."""


def test_a_truncated_or_foreign_checkpoint_file_is_named_in_a_value_error(tmp_path):
    ckpt, _ = ddqn_ckpt()
    path = nets.save_checkpoint(ckpt, tmp_path / "c.pt")
    data = path.read_bytes()
    for cut in (len(data) // 2, 10, 0):
        path.write_bytes(data[:cut])
        with pytest.raises(ValueError, match=rf"{path} is corrupt or truncated"):
            nets.load_checkpoint(path)
    path.write_bytes(b"not a checkpoint at all " * 20)
    with pytest.raises(ValueError, match=rf"{path} is corrupt or truncated"):
        nets.load_checkpoint(path)
    torch.save({"obj": Opaque()}, path)
    with pytest.raises(ValueError, match="objects other than tensors"):
        nets.load_checkpoint(path)
    torch.save({"state_dict": ckpt["state_dict"]}, path)  # someone else's torch file
    with pytest.raises(ValueError, match=rf"{path} is not a segswarm checkpoint"):
        nets.load_checkpoint(path)
    with pytest.raises(FileNotFoundError):
        nets.load_checkpoint(tmp_path / "missing.pt")


def test_a_network_of_the_wrong_size_is_refused_at_load(tmp_path):
    ckpt, _ = ddqn_ckpt()
    small = nets.build_qnet(16, 3, [8, 8], "symlog")  # 3 outputs, 9 recorded
    bad = {**ckpt, "state_dict": nets.detached(small)}
    path = nets.save_checkpoint(bad, tmp_path / "c.pt")
    with pytest.raises(ValueError, match=rf"{path}: .* 3 outputs .* 9"):
        nets.load_policy(path)
    nets.save_checkpoint(ckpt, path)
    with pytest.raises(ValueError, match=r"has 9 outputs but the env has .* 5"):
        nets.load_policy(path, n_actions=5)
    with pytest.raises(ValueError, match=r"16 inputs but the env has .* 19"):
        nets.load_policy(path, obs_size=19)
    assert nets.load_policy(path, n_actions=9, obs_size=16)(np.zeros(16)) in range(9)


class _Fixed(nets.GreedyPolicy):
    """A greedy policy that always answers action 2 (counts its calls)."""

    def __init__(self):
        super().__init__(torch.nn.Identity(), "paper")
        self.calls = 0

    def __call__(self, obs):
        self.calls += 1
        return 2


def test_epsilon_greedy_acts_randomly_with_probability_eps():
    obs = np.zeros(4, dtype=np.float32)
    never = nets.EpsilonGreedyPolicy(_Fixed(), 5, 0.0, seed=1)
    assert [never(obs) for _ in range(200)] == [2] * 200
    always = nets.EpsilonGreedyPolicy(_Fixed(), 5, 1.0, seed=1)
    draws = np.array([always(obs) for _ in range(5000)])
    assert always.greedy.calls == 0  # every action drawn
    counts = np.bincount(draws, minlength=5)
    assert counts.sum() == 5000 and np.all(np.abs(counts - 1000) < 4 * 30)  # ~ 4 SD
    # eps = 0.2 over 5 actions: the greedy policy is asked 80 % of the time,
    # and 4/5 of the random draws miss its action: 16 % of the actions differ
    some = nets.EpsilonGreedyPolicy(_Fixed(), 5, 0.2, seed=3)
    acts = np.array([some(obs) for _ in range(10_000)])
    assert abs(some.greedy.calls - 8000) < 4 * 40
    assert abs(np.mean(acts != 2) - 0.16) < 4 * 0.0037
    # one seed, one sequence of actions
    again = nets.EpsilonGreedyPolicy(_Fixed(), 5, 0.2, seed=3)
    assert [again(obs) for _ in range(10_000)] == acts.tolist()
    for eps in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match=r"eps must be in \[0, 1\]"):
            nets.EpsilonGreedyPolicy(_Fixed(), 5, eps, seed=0)
    with pytest.raises(ValueError, match="n_actions must be >= 1"):
        nets.EpsilonGreedyPolicy(_Fixed(), 0, 0.1, seed=0)
