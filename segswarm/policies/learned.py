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
import re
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


def load_npz(
    path: str | Path, *, n_actions: int | None = None, obs_size: int | None = None
) -> NumpyGreedyPolicy:
    """A greedy policy from an exported ``.npz``.

    ``n_actions`` and ``obs_size``, when given, are those of the env it will
    act in: a network of other sizes is refused here, not at its first step.

    Raises:
        ValueError: The file is not an exported network (the message names it
            and what is missing) or its sizes do not fit.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (FileNotFoundError, IsADirectoryError, PermissionError):
        raise
    except Exception as err:  # zip, pickle and format errors of every kind
        raise ValueError(f"{path} is not an .npz file ({err})") from None
    n = sum(1 for k in arrays if re.fullmatch(r"w\d+", k))
    missing = [
        k
        for k in ("meta", *(f"{p}{i}" for i in range(max(n, 1)) for p in "wb"))
        if k not in arrays
    ]
    if missing:
        raise ValueError(
            f"{path} is not an exported segswarm network: missing {missing} "
            f"(found {sorted(arrays)})"
        )
    try:
        meta = json.loads(str(arrays["meta"]))
        cfg = meta["config"]
        transform = cfg["obs_transform"]
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(
            f"{path}: its meta is not the JSON of an exported network "
            f"(needs config.obs_transform): {err!r}"
        ) from None
    weights = [arrays[f"w{i}"] for i in range(n)]
    biases = [arrays[f"b{i}"] for i in range(n)]
    _check_layers(str(path), weights, biases)
    found = (int(weights[0].shape[1]), int(weights[-1].shape[0]))
    for i, what in ((0, "observation size"), (1, "number of actions")):
        unit = "inputs" if i == 0 else "outputs"
        recorded = meta.get("obs_size" if i == 0 else "n_actions")
        for want, whose in (
            (recorded, "its meta records"),
            ((obs_size, n_actions)[i], "the env has"),
        ):
            if want is not None and int(want) != found[i]:
                raise ValueError(
                    f"{path}: the network has {found[i]} {unit} but {whose} "
                    f"{what} {int(want)}: it was trained for another env"
                )
    return NumpyGreedyPolicy(weights, biases, transform, cfg)


def _check_layers(
    path: str, weights: list[np.ndarray], biases: list[np.ndarray]
) -> None:
    """Each layer's input is the previous one's output; biases fit."""
    width = None
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.ndim != 2 or b.shape != (w.shape[0],):
            raise ValueError(
                f"{path}: layer {i} has weights {w.shape} and biases {b.shape}"
            )
        if width is not None and w.shape[1] != width:
            raise ValueError(
                f"{path}: layer {i} takes {w.shape[1]} inputs, layer {i - 1} "
                f"gives {width}"
            )
        width = w.shape[0]


def shipped_checkpoints() -> dict[str, Path]:
    """Name -> ``.npz`` path of the learners in ``segswarm/checkpoints/``."""
    return {p.stem: p for p in sorted(CHECKPOINTS.glob("*.npz"))}


def shipped_policy(
    name: str, *, n_actions: int | None = None, obs_size: int | None = None
) -> NumpyGreedyPolicy:
    """A shipped learner by name (``"ddqn-5x2"``); sizes as in :func:`load_npz`."""
    found = shipped_checkpoints()
    if name not in found:
        raise ValueError(f"no shipped learner {name!r}: choose from {sorted(found)}")
    return load_npz(found[name], n_actions=n_actions, obs_size=obs_size)
