"""Networks and checkpoints every learning baseline shares.

The Q-network of :mod:`baselines.ddqn`, the shared Q-network of
:mod:`baselines.marl_value` and the actor of :mod:`baselines.marl_ppo` are the
same multilayer perceptron (:func:`build_qnet`); the critics reuse
:class:`SymLog`. A checkpoint is a plain dict of tensors and primitives, written
atomically and loaded with ``weights_only=True``; this module turns one back
into an ``obs -> action`` policy, so evaluation and the experiment studies need
no algorithm module to run a trained learner.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from baselines.common import atomic_write

DDQN_FORMAT = "segswarm-ddqn-v1"  # one learner: baselines.ddqn
MARL_FORMAT = "segswarm-marl-v1"  # a team, any algorithm: marl_value, marl_ppo
TRANSFORMS = ("symlog", "none")


class SymLog(nn.Module):
    """sign(x) * log(1 + |x|): robot counts from 0 to 199 on one scale.

    Counts grow with the swarm (global sensing sees every robot), so a learner
    trained on 10 robots meets larger inputs when extrapolating; the log keeps
    them in the range it was trained on without a setup-specific constant.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the transform elementwise."""
        return torch.sign(x) * torch.log1p(torch.abs(x))


def parse_hidden(text: str) -> list[int]:
    """Hidden layer sizes from ``"64,64"`` (empty entries ignored)."""
    return [int(h) for h in text.split(",") if h.strip()]


def build_qnet(
    obs_size: int, n_actions: int, hidden: Sequence[int], obs_transform: str
) -> nn.Sequential:
    """The network: [SymLog] -> Linear/ReLU x len(hidden) -> Linear."""
    if obs_transform not in TRANSFORMS:
        raise ValueError(f"obs_transform must be symlog or none: {obs_transform!r}")
    layers: list[nn.Module] = [SymLog() if obs_transform == "symlog" else nn.Identity()]
    width = obs_size
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, n_actions))
    return nn.Sequential(*layers)


def detached(module: nn.Module) -> dict[str, torch.Tensor]:
    """A copy of ``module``'s state dict, cut from the autograd graph."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


# -- checkpoint files ------------------------------------------------------------


def save_checkpoint(ckpt: dict[str, Any], path: str | Path) -> Path:
    """Write ``ckpt`` to ``path`` atomically (tmp file + ``os.replace``)."""
    return atomic_write(path, lambda tmp: torch.save(ckpt, tmp))


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint dict on CPU, tensors and primitives only."""
    ckpt: dict[str, Any] = torch.load(path, map_location="cpu", weights_only=True)
    return ckpt


def _check_format(ckpt: dict[str, Any], expected: str) -> None:
    if ckpt.get("format") != expected:
        raise ValueError(f"not a {expected} checkpoint: {ckpt.get('format')}")


# -- one learner -------------------------------------------------------------------


class GreedyPolicy:
    """``obs -> argmax_a Q(obs, a)`` of a Q-network, on CPU, without gradients.

    Attributes:
        observation: The env observation the network reads (``paper`` or
            ``paper+goal``); evaluate with the same.
    """

    def __init__(self, qnet: nn.Module, observation: str = "paper") -> None:
        self.qnet = qnet
        self.observation = observation

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(obs, ·) for one observation or a batch."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
            return self.qnet(x).numpy()

    def __call__(self, obs: np.ndarray) -> int:
        """The greedy action for one observation."""
        return int(np.argmax(self.q_values(obs)))


def policy_from_checkpoint(ckpt: dict[str, Any]) -> GreedyPolicy:
    """The greedy policy of a Double DQN checkpoint dict."""
    _check_format(ckpt, DDQN_FORMAT)
    cfg = ckpt["config"]
    qnet = build_qnet(
        ckpt["obs_size"],
        ckpt["n_actions"],
        parse_hidden(cfg["hidden"]),
        cfg["obs_transform"],
    )
    qnet.load_state_dict(ckpt["state_dict"])
    qnet.eval()
    return GreedyPolicy(qnet, cfg["observation"])


def load_policy(path: str | Path) -> GreedyPolicy:
    """A Double DQN checkpoint file as an ``obs -> action`` callable."""
    return policy_from_checkpoint(load_checkpoint(path))


# -- a team ------------------------------------------------------------------------


class TeamGreedyPolicy:
    """``obs (k, d) -> actions (k,)`` from a shared network, one row per learner.

    ``mode="greedy"`` takes the argmax (a Q-network's greedy action, a policy
    network's mode); ``mode="sample"`` samples the categorical policy of the
    logits with its own seeded generator (PPO's learners are stochastic: their
    mode can be much worse than the policy itself). Attributes: ``observation``,
    the env observation it reads, and ``mode``.
    """

    def __init__(
        self,
        net: nn.Module,
        observation: str = "paper",
        mode: str = "greedy",
        seed: int = 0,
    ) -> None:
        if mode not in ("greedy", "sample"):
            raise ValueError(f"mode must be greedy or sample: {mode!r}")
        self.net = net.eval()
        self.observation = observation
        self.mode = mode
        self._gen = torch.Generator().manual_seed(seed)

    def reseed(self, seed: int) -> None:
        """Restart the sampling generator (evaluation calls it per episode)."""
        self._gen.manual_seed(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Actions for every row of ``obs``."""
        with torch.no_grad():
            out = self.net(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
            if self.mode == "greedy":
                return out.argmax(-1).numpy()
            probs = torch.softmax(out, -1).reshape(-1, out.shape[-1])
            pick = torch.multinomial(probs, 1, generator=self._gen)
            return pick.reshape(out.shape[:-1]).numpy()


def team_policy_from_checkpoint(
    ckpt: dict[str, Any], mode: str | None = None, seed: int = 0
) -> TeamGreedyPolicy:
    """The decentralised team policy of a MARL checkpoint (any algorithm).

    ``mode`` defaults to the checkpoint's ``eval_mode`` (``"greedy"`` for IQL,
    VDN and QMIX, ``"sample"`` for MAPPO and IPPO).
    """
    _check_format(ckpt, MARL_FORMAT)
    net = build_qnet(
        ckpt["obs_size"],
        ckpt["n_actions"],
        parse_hidden(ckpt["hidden"]),
        ckpt["obs_transform"],
    )
    net.load_state_dict(ckpt["state_dict"])
    return TeamGreedyPolicy(
        net,
        ckpt["config"]["observation"],
        mode or ckpt.get("eval_mode", "greedy"),
        seed,
    )


def load_team_policy(path: str | Path) -> TeamGreedyPolicy:
    """A MARL checkpoint file as a team policy."""
    return team_policy_from_checkpoint(load_checkpoint(path))
