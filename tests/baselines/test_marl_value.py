"""IQL, VDN, QMIX: masked TD loss, smoke runs, determinism."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.learners.nets import build_qnet, load_team_policy  # noqa: E402
from baselines.learners.value import (  # noqa: E402 - after the importorskip
    MARLValueConfig,
    _StateMixer,
    _SumMixer,
    td_loss,
    train,
)


def test_config_validates_names_the_field():
    with pytest.raises(ValueError, match="algo"):
        MARLValueConfig(algo="coma")
    with pytest.raises(ValueError, match="mixer_state"):
        MARLValueConfig(mixer_state="everything")
    with pytest.raises(ValueError, match="eps_fraction"):
        MARLValueConfig(eps_fraction=0.0)


@pytest.mark.parametrize("algo", ["iql", "vdn", "qmix", "qmix+active"])
def test_td_loss_ignores_everything_a_finished_learner_reports(staggered, algo):
    data = staggered
    torch.manual_seed(0)
    qnet = build_qnet(16, 9, [16], "symlog")
    tq = build_qnet(16, 9, [16], "symlog")
    s_dim = data["state"].shape[-1]
    mixer = tmixer = None
    if algo == "vdn":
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
    assert float(after.detach()) == pytest.approx(float(base.detach()))
    # ... while what an active learner reports does reach it.
    junk["next", "reward"][~off, 1] += 5.0
    moved = td_loss(junk, qnet, tq, mixer, tmixer, 0.99, with_active=flags)
    assert float(moved.detach()) != pytest.approx(float(base.detach()))


def tiny(algo, out=""):
    return MARLValueConfig(
        algo=algo,
        total_frames=300,
        init_random_frames=100,
        worlds=5,
        frames_per_batch=50,
        updates_per_frame=0.06,
        batch_size=16,
        eval_episodes=1,
        progress=False,
        tensorboard=False,
        seed=2,
        out=out,
    )


@pytest.mark.parametrize("algo", ["iql", "vdn", "qmix"])
def test_value_methods_train_save_and_act(algo, tmp_path):
    ckpt = train(tiny(algo, str(tmp_path)))
    # 0.06 gradient steps per frame from the last random batch on: 250 frames.
    assert ckpt["frames"] == 300 and ckpt["updates"] == 15
    assert "eval/success_rate" in ckpt["final_eval"]
    assert bool(ckpt["mixer_state_dict"]) == (algo == "qmix")  # VDN: no weights
    policy = load_team_policy(tmp_path / "checkpoint.pt")
    act = policy(np.zeros((2, 16), np.float32))
    assert act.shape == (2,) and set(act.tolist()) <= set(range(9))
    names = {
        line.split(",")[1]
        for line in (tmp_path / "metrics.csv").read_text().split()[1:]
    }
    assert {"train/loss", "time/fps"} <= names


def test_value_training_is_deterministic():
    a = train(tiny("qmix"))
    b = train(tiny("qmix"))
    for k, v in a["state_dict"].items():
        assert torch.equal(v, b["state_dict"][k])
