"""numpy-only inference: the exporter, the loader, the shipped learners."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import segswarm  # noqa: E402 - after the importorskip
from baselines.learners import nets  # noqa: E402
from baselines.learners.inference import (  # noqa: E402
    export_npz,
    load_policy,
    shipped_checkpoints,
    shipped_policy,
)

SHIPPED = Path(segswarm.__file__).parent / "checkpoints"


def ddqn_ckpt():
    torch.manual_seed(0)
    qnet = nets.build_qnet(16, 9, [12, 12], "symlog")
    return {
        "format": nets.DDQN_FORMAT,
        "config": {
            "hidden": "12,12",
            "obs_transform": "symlog",
            "observation": "paper",
            "setup": "5x1",
        },
        "obs_size": 16,
        "n_actions": 9,
        "state_dict": nets.detached(qnet),
    }


def test_numpy_export_acts_like_the_torch_policy(tmp_path):
    ckpt = ddqn_ckpt()
    nets.save_checkpoint(ckpt, tmp_path / "p.pt")
    export_npz(ckpt, tmp_path / "p.npz")
    torch_policy = load_policy(tmp_path / "p.pt")
    numpy_policy = load_policy(tmp_path / "p.npz")
    assert isinstance(torch_policy, nets.GreedyPolicy)
    obs = np.random.default_rng(0).integers(-4, 5, size=(64, 16)).astype(np.float32)
    assert np.allclose(
        torch_policy.q_values(obs), numpy_policy.q_values(obs), atol=1e-5
    )
    assert [torch_policy(o) for o in obs] == [numpy_policy(o) for o in obs]
    assert numpy_policy.config["setup"] == "5x1"


def test_shipped_learners_resolve_by_name():
    names = sorted(shipped_checkpoints())
    if not names:
        pytest.skip("no shipped checkpoints")
    assert shipped_policy(names[0])(np.zeros(16, np.float32)) in range(9)
    with pytest.raises(ValueError, match="no shipped learner"):
        shipped_policy("ddqn-99x9")


def test_shipped_checkpoints_load_in_both_forms_alike():
    paths = sorted(SHIPPED.glob("*.pt"))
    if not paths:
        pytest.skip("no shipped checkpoints")
    obs = np.random.default_rng(2).integers(-4, 5, size=(32, 16)).astype(np.float32)
    for path in paths:
        pt, npz = load_policy(path), load_policy(path.with_suffix(".npz"))
        assert [pt(o) for o in obs] == [npz(o) for o in obs]
