"""Trained learners without torch: a Q-network's weights as numpy arrays.

The Double DQN baseline (``baselines/ddqn.py``) exports its Q-network to an
``.npz`` (layers ``w0, b0, w1, b1, ...`` and a JSON ``meta`` with the training
config). :func:`load_npz` turns one into an ``obs -> action`` callable, and the
learners shipped in ``segswarm/checkpoints/`` load by name with
:func:`shipped_policy` — numpy only, so ``segswarm demo --learner-policy
ddqn-5x2`` works from a plain ``pip install segswarm``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

CHECKPOINTS = Path(__file__).resolve().parent.parent / "checkpoints"


class NumpyGreedyPolicy:
    """argmax_a Q(obs, a) of an MLP [symlog] -> (Linear, ReLU)* -> Linear.

    Attributes:
        observation: The env observation the network reads (``"paper"``, ...).
        config: The training config (primitives).
    """

    def __init__(
        self,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        obs_transform: str,
        config: dict[str, Any],
    ) -> None:
        self.weights = weights
        self.biases = biases
        self.symlog = obs_transform == "symlog"
        self.config = config
        self.observation = str(config.get("observation", "paper"))

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(obs, ·) for one observation or a batch."""
        x = np.asarray(obs, dtype=np.float32)
        if self.symlog:
            x = np.sign(x) * np.log1p(np.abs(x))
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ w.T + b
            if i < last:
                x = np.maximum(x, 0.0)
        return x

    def __call__(self, obs: np.ndarray) -> int:
        """The greedy action for one observation."""
        return int(np.argmax(self.q_values(obs)))


def load_npz(path: str | Path) -> NumpyGreedyPolicy:
    """A greedy policy from an exported ``.npz``."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        n = sum(1 for k in data.files if k.startswith("w"))
        weights = [data[f"w{i}"] for i in range(n)]
        biases = [data[f"b{i}"] for i in range(n)]
    cfg = meta["config"]
    return NumpyGreedyPolicy(weights, biases, cfg["obs_transform"], cfg)


def shipped_checkpoints() -> dict[str, Path]:
    """Name -> ``.npz`` path of the learners in ``segswarm/checkpoints/``."""
    return {p.stem: p for p in sorted(CHECKPOINTS.glob("*.npz"))}


def shipped_policy(name: str) -> NumpyGreedyPolicy:
    """A shipped learner by name (``"ddqn-5x2"``)."""
    found = shipped_checkpoints()
    if name not in found:
        raise ValueError(f"no shipped learner {name!r}: choose from {sorted(found)}")
    return load_npz(found[name])
