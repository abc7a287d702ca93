"""The imitation reference: DAgger's data, its fit, and the suite study."""

from __future__ import annotations

import dataclasses
import sqlite3

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.engine import grid  # noqa: E402 - after the importorskip
from baselines.learners import get_learner  # noqa: E402
from baselines.learners.imitation import ImitationConfig, _fit, train  # noqa: E402
from baselines.learners.nets import build_qnet  # noqa: E402

TINY = {"task": "unassisted", "total_frames": 301, "rounds": 3, "epochs": 2}


@pytest.fixture(scope="module")
def ckpt():
    return train(get_learner("imitation").config(4, "5x1", TINY))


def test_the_rounds_label_exactly_the_budget_deterministically(ckpt):
    assert ckpt["frames"] == 301
    # 301 = 101 + 100 + 100: the first round takes the remainder.
    assert [h["pairs"] for h in ckpt["history"]] == [101, 201, 301]
    again = train(get_learner("imitation").config(4, "5x1", TINY))
    assert all(
        torch.equal(ckpt["state_dict"][k], again["state_dict"][k])
        for k in ckpt["state_dict"]
    )
    assert ckpt["config"]["observation"] == "paper"  # the task's, recorded


def test_the_fit_learns_a_rule_it_can_represent():
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(2000, 16)).astype(np.float32)
    act = np.argmax(obs[:, :9], axis=1)  # a labelling a small network can learn
    cfg = ImitationConfig(epochs=30, lr=3e-3)
    torch.manual_seed(0)
    net = build_qnet(16, 9, [64, 64], "none")
    assert _fit(net, obs, act, cfg) > 0.9
    with torch.no_grad():
        test = rng.normal(size=(500, 16)).astype(np.float32)
        guess = net(torch.as_tensor(test)).argmax(dim=1).numpy()
    assert (guess == np.argmax(test[:, :9], axis=1)).mean() > 0.8


def test_bad_settings_are_refused_naming_the_field():
    with pytest.raises(ValueError, match="rounds must be >= 1"):
        ImitationConfig(rounds=0)
    with pytest.raises(ValueError, match="total_frames must be >= rounds"):
        ImitationConfig(total_frames=2, rounds=3)


def test_imitation_runs_through_the_suite_study(tmp_path):
    from baselines.studies.suite.presets import SUITE_PRESETS
    from baselines.studies.suite.study import STUDY

    preset = dataclasses.replace(
        SUITE_PRESETS["suite-tiny"],
        name="tiny-imitation",
        cells=(("unassisted", "5x1"),),
        repetitions=1,
        learners=("imitation",),
        heuristics=(),
        ceilings=(),
        settings={"imitation": {k: v for k, v in TINY.items() if k != "task"}},
    )
    grid.run(STUDY, preset, tmp_path, workers=0)
    con = sqlite3.connect(tmp_path / grid.DB_NAME)
    rows = con.execute("SELECT policy, train_frames FROM suite_runs").fetchall()
    con.close()
    assert rows == [("imitation", 301)]
