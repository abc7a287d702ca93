"""MAPPO, IPPO: smoke runs, determinism, the outcome rates they log."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.learners.nets import load_team_policy  # noqa: E402
from baselines.learners.ppo import MARLPPOConfig, train  # noqa: E402
from baselines.learners.ppo_loss import entropy_weight  # noqa: E402
from baselines.scoring.team_evaluate import evaluate_team, summarise_team  # noqa: E402
from baselines.teams import Team  # noqa: E402 - after the importorskip
from tests.baselines.tiny_ppo import tiny_ppo  # noqa: E402


def test_config_validates_names_the_field():
    with pytest.raises(ValueError, match="clip_epsilon"):
        MARLPPOConfig(clip_epsilon=1.5)
    with pytest.raises(ValueError, match="algo"):
        MARLPPOConfig(algo="iql")


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_ppo_methods_train_save_and_act(algo, tmp_path):
    cfg = tiny_ppo(
        algo=algo,
        total_frames=400,
        epochs=2,
        eval_episodes=1,
        seed=1,
        out=str(tmp_path),
    )
    ckpt = train(cfg)
    assert ckpt["frames"] == 400 and ckpt["updates"] == 2
    assert ckpt["eval_mode"] == "sample"
    again = train(MARLPPOConfig(**{**cfg.__dict__, "out": ""}))
    for k, v in ckpt["state_dict"].items():
        assert torch.equal(v, again["state_dict"][k])
    # the training curve is kept without an output folder too, and is the same
    steps, entropy = again["curves"]["train/entropy"]
    assert steps == [200, 400]  # one point per PPO iteration
    # a categorical policy's entropy lies in (0, log n_actions]
    assert all(0 < e <= np.log(ckpt["n_actions"]) + 1e-6 for e in entropy)
    assert again["curves"] == ckpt["curves"]
    policy = load_team_policy(tmp_path / "checkpoint.pt")
    assert policy.mode == "sample"
    s = summarise_team(evaluate_team(policy, Team.parse("5x2/k2"), 2, seed=0))
    assert s["learner_episodes"] == 4
    assert (
        sum(s[k] for k in ("success", "collision", "lost", "captured", "timeout")) == 4
    )
    names = {
        line.split(",")[1]
        for line in (tmp_path / "metrics.csv").read_text().split()[1:]
    }
    rates = {f"train/{o}_rate" for o in ("success", "collision", "lost", "timeout")}
    assert rates | {"train/policy_loss", "time/fps"} <= names


def test_entropy_weight_runs_in_a_straight_line_to_its_end_value():
    constant = MARLPPOConfig(entropy_coef=0.02)
    assert entropy_weight(constant, 5_000, 10_000) == 0.02
    cfg = MARLPPOConfig(entropy_coef=0.05, entropy_coef_end=0.01)
    assert entropy_weight(cfg, 0, 10_000) == 0.05
    assert entropy_weight(cfg, 2_500, 10_000) == pytest.approx(0.04)
    assert entropy_weight(cfg, 10_000, 10_000) == pytest.approx(0.01)
    assert entropy_weight(cfg, 12_000, 10_000) == pytest.approx(0.01)  # no overshoot
    with pytest.raises(ValueError, match="entropy_coef_end must be >= 0"):
        MARLPPOConfig(entropy_coef_end=-0.1)


def test_an_optional_float_option_takes_a_number_or_none():
    import argparse

    from baselines.common import add_dataclass_args, dataclass_from_args

    parser = argparse.ArgumentParser()
    add_dataclass_args(parser, MARLPPOConfig)
    cfg = dataclass_from_args(MARLPPOConfig, parser.parse_args([]))
    assert cfg.entropy_coef_end is None
    ns = parser.parse_args(["--entropy-coef-end", "0.002"])
    assert dataclass_from_args(MARLPPOConfig, ns).entropy_coef_end == 0.002
    ns = parser.parse_args(["--entropy-coef-end", "None"])
    assert dataclass_from_args(MARLPPOConfig, ns).entropy_coef_end is None


def test_a_decaying_entropy_bonus_is_applied_and_logged_per_iteration(tmp_path):
    cfg = tiny_ppo(
        algo="ippo",
        team="5x2/k1/random",
        total_frames=600,
        seed=3,
        entropy_coef=0.3,
        entropy_coef_end=0.0,
        out=str(tmp_path),
    )
    ckpt = train(cfg)
    logged = [
        (int(step), float(value))
        for step, name, value, _ in (
            line.split(",")
            for line in (tmp_path / "metrics.csv").read_text().split()[1:]
        )
        if name == "train/entropy_coef"
    ]
    # 600 frames in three rollouts of 200: the weight after each rollout
    assert logged == [(200, pytest.approx(0.2)), (400, pytest.approx(0.1)), (600, 0.0)]
    constant = train(
        MARLPPOConfig(**{**cfg.__dict__, "entropy_coef_end": None, "out": ""})
    )
    differs = any(
        not torch.equal(v, constant["state_dict"][k])
        for k, v in ckpt["state_dict"].items()
    )
    assert differs  # the schedule reached the gradient
