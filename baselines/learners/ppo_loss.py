"""PPO's pieces apart from its loop: the critic, the clipped loss, the sampler.

:func:`ppo_loss` is the clipped surrogate of Schulman et al. (2017) over the
(row, learner) entries that acted, with a value term and an entropy bonus; two
optional terms serve a kickstarted learner (:mod:`baselines.learners.kickstart`):

* ``distill``: a cross-entropy of the actor against the rule's action on the
  states PPO itself collected, weighted by :func:`distill_weight` (falling
  linearly to 0 at the last frame, the kickstarting loss of Schmitt et al.
  2018): the learner leaves the rule only as fast as the returns pull it away;
* ``actor_on=False`` (while ``critic_warmup`` frames run): only the critic
  learns, so a fitted actor is not pushed around by a critic that still
  knows nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from torch import nn

from baselines.learners.nets import SymLog

if TYPE_CHECKING:
    from baselines.learners.ppo import MARLPPOConfig


class Critic(nn.Module):
    """``V(o_i)`` (IPPO) or ``V(state, o_i)`` (MAPPO), inputs through SymLog."""

    def __init__(
        self, obs_size: int, state_dim: int, hidden: Sequence[int], central: bool
    ) -> None:
        super().__init__()
        self.central = central
        width = obs_size + (state_dim if central else 0)
        layers: list[nn.Module] = [SymLog()]
        for h in hidden:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(..., k, d) observations, (..., S) states -> (..., k) values."""
        x = obs
        if self.central:
            s = state.unsqueeze(-2).expand(*obs.shape[:-1], state.shape[-1])
            x = torch.cat([s, obs], dim=-1)
        return self.net(x).squeeze(-1)


def entropy_weight(cfg: MARLPPOConfig, frames: int, total_frames: int) -> float:
    """The entropy bonus's weight once ``frames`` of ``total_frames`` are collected.

    ``cfg.entropy_coef`` throughout, or (with ``cfg.entropy_coef_end``) the
    straight line from it at frame 0 to ``entropy_coef_end`` at the last frame.
    """
    if cfg.entropy_coef_end is None:
        return cfg.entropy_coef
    done = min(1.0, frames / total_frames)
    return cfg.entropy_coef + (cfg.entropy_coef_end - cfg.entropy_coef) * done


def distill_weight(cfg: MARLPPOConfig, frames: int, total_frames: int) -> float:
    """The distillation term's weight: ``cfg.kickstart_coef`` falling to 0 at the end.

    ``frames`` counts the rollouts collected so far, this one included.
    """
    if cfg.kickstart_coef == 0:
        return 0.0
    return cfg.kickstart_coef * max(0.0, 1.0 - frames / total_frames)


def ppo_loss(
    actor: nn.Module,
    critic: Critic,
    batch: dict[str, torch.Tensor],
    cfg: MARLPPOConfig,
    entropy_coef: float | None = None,
    distill: float = 0.0,
    actor_on: bool = True,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Clipped PPO objective over a minibatch of (row, learner) entries that acted.

    ``entropy_coef`` weighs the entropy bonus (default: ``cfg.entropy_coef``);
    ``distill`` the cross-entropy against ``batch["rule"]`` (the rule's
    actions; needed when ``distill > 0``); ``actor_on=False`` leaves the
    policy terms out (the value loss alone: module doc).
    """
    if entropy_coef is None:
        entropy_coef = cfg.entropy_coef
    logits = actor(batch["obs"])
    dist = torch.distributions.Categorical(logits=logits)
    logp = dist.log_prob(batch["action"])
    ratio = torch.exp(logp - batch["logp"])
    adv = batch["adv"]
    surrogate = torch.min(
        ratio * adv,
        torch.clamp(ratio, 1 - cfg.clip_epsilon, 1 + cfg.clip_epsilon) * adv,
    )
    value = critic.net(batch["critic_in"]).squeeze(-1)
    value_loss = nn.functional.mse_loss(value, batch["ret"])
    entropy = dist.entropy().mean()
    loss = cfg.value_coef * value_loss
    cross = None
    if actor_on:
        loss = loss - surrogate.mean() - entropy_coef * entropy
        if distill > 0:
            cross = nn.functional.cross_entropy(logits, batch["rule"])
            loss = loss + distill * cross
    with torch.no_grad():
        stats = {
            "train/policy_loss": float(-surrogate.mean()),
            "train/value_loss": float(value_loss),
            "train/entropy": float(entropy),
            "train/clip_fraction": float(
                ((ratio - 1).abs() > cfg.clip_epsilon).float().mean()
            ),
        }
        if cross is not None:
            stats["train/distill_loss"] = float(cross)
    return loss, stats


class Sample(nn.Module):
    """Actions sampled from the actor's categorical policy, with ``gen``."""

    def __init__(self, actor: nn.Module, gen: torch.Generator) -> None:
        super().__init__()
        self.actor = actor
        self.gen = gen

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """(..., d) observations -> (...) actions."""
        probs = torch.softmax(self.actor(obs), -1)
        pick = torch.multinomial(
            probs.reshape(-1, probs.shape[-1]), 1, generator=self.gen
        )
        return pick.reshape(obs.shape[:-1])


__all__ = ["Critic", "Sample", "distill_weight", "entropy_weight", "ppo_loss"]
