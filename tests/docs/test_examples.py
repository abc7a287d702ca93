"""The ecosystem scripts in examples/ run at small sizes and do what they say."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = ["--groups", "2", "--robots-per-group", "5", "--max-steps", "30"]


def load(name: str):
    """Import examples/<name>.py as a module (examples/ is not a package)."""
    spec = importlib.util.spec_from_file_location(
        f"example_{name}", EXAMPLES / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(EXAMPLES))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(EXAMPLES))
    return module


def test_every_example_is_tested():
    tested = {
        "pettingzoo_parallel",
        "pettingzoo_aec",
        "gymnasium_vector",
        "torchrl_pettingzoo",
        "supersuit_wrappers",
        "record_video",
        "torchrl_ddqn",
        "torchrl_marl_iql",
    }
    scripts = {p.stem for p in EXAMPLES.glob("*.py") if not p.stem.startswith("_")}
    assert scripts == tested


def test_pettingzoo_parallel():
    outcomes = load("pettingzoo_parallel").main([*SMALL, "--learners", "2"])
    from segswarm import OUTCOMES

    assert set(outcomes) == {"learner_0", "learner_1"}
    assert all(o in OUTCOMES[1:] for o in outcomes.values())


def test_pettingzoo_aec():
    turns = load("pettingzoo_aec").main([*SMALL, "--learners", "2"])
    assert 2 <= turns <= 2 * 31  # each learner acts once a step, and once when done


def test_gymnasium_vector_both_ways_agree():
    out = load("gymnasium_vector").main([*SMALL, "--num-envs", "3", "--steps", "40"])
    assert out["make_vec"].shape == (3,)
    # Same seeds, actions and auto-reset mode: the batched env is the sync loop.
    np.testing.assert_allclose(out["make_vec"], out["SyncVectorEnv"], atol=1e-5)


def test_torchrl_check_env_specs():
    pytest.importorskip("torchrl", reason="torchrl is in the train extra")
    rollout = load("torchrl_pettingzoo").main([*SMALL, "--steps", "8"])
    assert rollout["next", "learner", "reward"].shape[-2:] == (2, 1)
    assert "state" in rollout


def test_torchrl_fixed_agent_count():
    pytest.importorskip("torchrl", reason="torchrl is in the train extra")
    rollout = load("torchrl_pettingzoo").main(
        [*SMALL, "--steps", "8", "--finished-agents", "stay"]
    )
    assert ("next", "learner", "info", "active") in rollout.keys(include_nested=True)


def test_supersuit_wrappers():
    pytest.importorskip("supersuit", reason="pip install supersuit")
    stacked, vec_shape = load("supersuit_wrappers").main([*SMALL, "--stack", "3"])
    assert stacked == (3 * 16,)
    assert vec_shape == (2, 16)


def test_record_video(tmp_path, monkeypatch):
    pytest.importorskip("pygame", reason="the render extra")
    iio = pytest.importorskip("imageio.v3", reason="the render extra")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    out = load("record_video").main([*SMALL, "--out", str(tmp_path / "ep.gif")])
    frames = iio.imread(out, index=None)
    assert frames.ndim == 4 and frames.shape[0] >= 2 and frames.shape[-1] in (3, 4)


def test_torchrl_ddqn_trains_and_evaluates():
    pytest.importorskip("torchrl", reason="torchrl is in the train extra")
    small = ["--groups", "2", "--robots-per-group", "3", "--max-steps", "30"]
    out = load("torchrl_ddqn").main([*small, "--frames", "600", "--episodes", "2"])
    # 3 batches of 200; updates from the second on (buffer >= 300): 10 each.
    assert out["updates"] == 20 and out["episodes"] == 2
    assert 0.0 <= out["success_rate"] <= 1.0


def test_torchrl_marl_iql_trains_over_the_pettingzoo_wrapper():
    pytest.importorskip("torchrl", reason="torchrl is in the train extra")
    small = ["--groups", "2", "--robots-per-group", "3", "--max-steps", "30"]
    out = load("torchrl_marl_iql").main([*small, "--learners", "2", "--frames", "200"])
    # One batch of 200 env steps fills the buffer past its warm-up (100): 10 updates.
    assert out["updates"] == 10
    assert np.isfinite(out["last_reward"])
