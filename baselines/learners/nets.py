"""Networks and checkpoints every learning baseline shares.

The Q-network of :mod:`baselines.learners.ddqn`, the shared Q-network of
:mod:`baselines.learners.value` and the actor of :mod:`baselines.learners.ppo` are the
same multilayer perceptron (:func:`build_qnet`); the critics reuse
:class:`SymLog`. A checkpoint is a plain dict of tensors and primitives, written
atomically and loaded with ``weights_only=True``; this module turns one back
into an ``obs -> action`` policy, so evaluation and the experiment studies need
no algorithm module to run a trained learner.
"""

from __future__ import annotations

import errno
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from baselines.common import atomic_write

DDQN_FORMAT = "segswarm-ddqn-v1"  # one learner: baselines.learners.ddqn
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


# Fault-injection tests set this to a folder: every checkpoint write then pauses
# between writing its temporary file and renaming it (after leaving a note in
# the folder), so that a kill lands mid-write at a known moment.
PAUSE_ENV = "SEGSWARM_PAUSE_CHECKPOINT_WRITE"
PAUSE_SECONDS = 120.0


class CheckpointNotSaved(OSError):
    """A learner file that could not be written (a full disk, a read-only one).

    The message names the file and why; its temporary file is removed and the
    file at the target, if any, left as it was.
    """


def save_checkpoint(
    ckpt: dict[str, Any],
    path: str | Path,
    *,
    before_rename: Callable[[], None] | None = None,
) -> Path:
    """Write ``ckpt`` to ``path`` atomically (tmp file + ``os.replace``).

    ``before_rename`` runs right before the rename and may raise to abandon the
    write (a pool worker checks there that its driver still runs).

    Raises:
        CheckpointNotSaved: The file could not be written: ``disk full`` where
            the system said ENOSPC, else its words, or torch's.
    """

    def write(tmp: str) -> None:
        # torch writes through a file of ours, closed when the write fails: a
        # file torch opened itself stays open as long as its error's traceback,
        # and the removed temporary's blocks with it (the disk stays full).
        try:
            with open(tmp, "wb") as f:
                torch.save(ckpt, f)
        except (OSError, RuntimeError) as err:  # torch words our OSError its own way
            raise CheckpointNotSaved(_not_saved(path, err)) from err
        pause = os.environ.get(PAUSE_ENV)
        if pause:
            Path(pause, f"paused-{os.getpid()}").write_text(tmp)
            time.sleep(PAUSE_SECONDS)

    try:
        return atomic_write(path, write, before_rename=before_rename)
    except CheckpointNotSaved:
        raise
    except OSError as err:  # the temporary file not made, or not renamed
        raise CheckpointNotSaved(_not_saved(path, err)) from err


def _not_saved(path: str | Path, err: BaseException) -> str:
    """Why ``path`` was not written: the first errno in ``err``'s chain, or its text."""
    seen: BaseException | None = err
    for _ in range(8):  # a chain is short; a cycle in one must not hang us
        if seen is None:
            break
        if isinstance(seen, OSError) and seen.errno is not None:
            why = {
                errno.ENOSPC: "disk full",
                errno.EDQUOT: "disk quota exceeded",
                errno.EROFS: "read-only file system",
            }.get(seen.errno, os.strerror(seen.errno))
            return f"cannot save the learner {path}: {why} ({seen.strerror})"
        seen = seen.__cause__ or seen.__context__
    text = str(err).strip().splitlines()
    return (
        f"cannot save the learner {path}: {type(err).__name__}: "
        f"{text[0][:200] if text else 'no message'}"
    )


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint dict on CPU, tensors and primitives only.

    Raises:
        FileNotFoundError: No file at ``path``.
        ValueError: The file is truncated or corrupt, holds other objects than
            tensors and primitives, or is not a segswarm checkpoint; the
            message names the file.
    """
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except (FileNotFoundError, IsADirectoryError, PermissionError):
        raise
    except Exception as err:  # torch raises anything from OSError to KeyError
        if "Unsupported global" in str(err):  # pickled classes: not ours
            raise ValueError(
                f"{path} is not a segswarm checkpoint: it holds objects other "
                "than tensors and primitives (refused unread)"
            ) from None
        detail = [ln for ln in str(err).splitlines() if "Unsupported" in ln] or [
            str(err).splitlines()[0] if str(err) else "no data"
        ]
        raise ValueError(
            f"{path} is corrupt or truncated ({type(err).__name__}: "
            f"{detail[0].strip()[:200]})"
        ) from None
    fmt = ckpt.get("format") if isinstance(ckpt, dict) else None
    if not (isinstance(fmt, str) and fmt.startswith("segswarm-")):
        what = f"format {fmt!r}" if isinstance(ckpt, dict) else type(ckpt).__name__
        raise ValueError(
            f"{path} is not a segswarm checkpoint ({what}; expected "
            f"{DDQN_FORMAT} or {MARL_FORMAT})"
        )
    return ckpt


def network_sizes(state_dict: Mapping[str, Any]) -> tuple[int, int]:
    """(inputs, outputs) of a :func:`build_qnet` network's state dict."""
    layers = sorted(int(k.split(".")[0]) for k in state_dict if k.endswith(".weight"))
    if not layers:
        raise ValueError("the state dict has no linear layers")
    first, last = state_dict[f"{layers[0]}.weight"], state_dict[f"{layers[-1]}.weight"]
    return int(first.shape[1]), int(last.shape[0])


def check_sizes(
    source: str,
    found: tuple[int, int],
    recorded: tuple[int | None, int | None],
    expected: tuple[int | None, int | None] = (None, None),
) -> None:
    """Refuse a network whose (inputs, actions) differ from those it should have.

    Args:
        source: What the network was read from (a path), for the message.
        found: The network's (inputs, outputs).
        recorded: (``obs_size``, ``n_actions``) its file records, if any.
        expected: The sizes the caller's env has, if known.
    """
    for i, what in ((0, "observation size"), (1, "number of actions")):
        for want, whose in (
            (recorded[i], "its file records"),
            (expected[i], "the env has"),
        ):
            if want is not None and int(want) != found[i]:
                unit = "inputs" if i == 0 else "outputs"
                raise ValueError(
                    f"{source}: the network has {found[i]} {unit} but {whose} "
                    f"{what} {int(want)}: it was trained for another env"
                )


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


class EpsilonGreedyPolicy:
    """A greedy policy that takes a uniformly random action with probability ``eps``.

    How Double DQN acts while it trains (its final exploration rate), and the
    evaluation protocol of DQN on Atari (Mnih et al. 2015: epsilon = 0.05). One
    generator, seeded once, draws both the coin and the random action, so a
    seed fixes every action.

    Attributes:
        greedy: The greedy policy.
        n_actions: The actions to draw from.
        eps: The probability of a random action, in [0, 1].
    """

    def __init__(
        self, greedy: GreedyPolicy, n_actions: int, eps: float, seed: int
    ) -> None:
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"eps must be in [0, 1]: {eps!r}")
        if n_actions < 1:
            raise ValueError(f"n_actions must be >= 1: {n_actions!r}")
        self.greedy = greedy
        self.n_actions = int(n_actions)
        self.eps = float(eps)
        self.observation = greedy.observation
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> int:
        """A random action with probability ``eps``, else the greedy one."""
        if self.rng.random() < self.eps:
            return int(self.rng.integers(self.n_actions))
        return self.greedy(obs)


def policy_from_checkpoint(
    ckpt: dict[str, Any],
    *,
    n_actions: int | None = None,
    obs_size: int | None = None,
    source: str = "checkpoint",
) -> GreedyPolicy:
    """The greedy policy of a Double DQN checkpoint dict.

    ``n_actions`` and ``obs_size``, when given, are the env's: a network of
    other sizes is refused (as is one whose sizes differ from its own record).
    """
    _check_format(ckpt, DDQN_FORMAT)
    cfg = ckpt["config"]
    check_sizes(
        source,
        network_sizes(ckpt["state_dict"]),
        (ckpt.get("obs_size"), ckpt.get("n_actions")),
        (obs_size, n_actions),
    )
    qnet = build_qnet(
        ckpt["obs_size"],
        ckpt["n_actions"],
        parse_hidden(cfg["hidden"]),
        cfg["obs_transform"],
    )
    qnet.load_state_dict(ckpt["state_dict"])
    qnet.eval()
    return GreedyPolicy(qnet, cfg["observation"])


def load_policy(
    path: str | Path, *, n_actions: int | None = None, obs_size: int | None = None
) -> GreedyPolicy:
    """A Double DQN checkpoint file as an ``obs -> action`` callable."""
    return policy_from_checkpoint(
        load_checkpoint(path), n_actions=n_actions, obs_size=obs_size, source=str(path)
    )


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
    check_sizes(
        "checkpoint",
        network_sizes(ckpt["state_dict"]),
        (ckpt.get("obs_size"), ckpt.get("n_actions")),
    )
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
