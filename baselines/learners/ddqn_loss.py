"""Double DQN's loss: torchrl's ``DQNLoss(double_dqn=True)`` on plain tensors.

:class:`DoubleDQNLoss` is the loss :mod:`baselines.learners.ddqn` trains with; its
tests compare it with torchrl's ``DQNLoss`` down to the weights of a whole run
(``tests/baselines/test_ddqn_loss.py``).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.objectives import LossModule
from torchrl.objectives.utils import distance_loss


class DoubleDQNLoss(LossModule):
    """torchrl's ``DQNLoss(double_dqn=True, delay_value=True)``, on plain tensors.

    The same loss, bit for bit (a test compares the losses, the gradients and
    the target updates with ``DQNLoss``'s on random batches): the online
    network's Q-value of the action taken, against the TD(0) target ``r + γ ·
    (1 - terminated) · Q_target(s', argmax_a Q(s', a))`` (ties to the first
    action, as torchrl's categorical Q-value actor breaks them), with the
    config's distance loss averaged over the batch. It calls the two networks
    directly instead of swapping parameter tensordicts into one module per
    forward pass, which is most of ``DQNLoss``'s cost per gradient step at this
    network size (it also skips the replay priorities, which the uniform buffer
    does not use).

    The parameters are registered the torchrl way
    (``convert_to_functional(..., create_target_params=True)``), so torchrl's
    ``HardUpdate`` / ``SoftUpdate`` update the target network, whose tensors
    are those target parameters.

    Args:
        actor: The Q-value actor (its parameters are the online network's).
        qnet: The network inside ``actor`` (observation -> Q-values).
        loss_function: ``"l2"``, ``"l1"`` or ``"smooth_l1"``.
        gamma: Discount factor.
    """

    # Declared as torchrl's losses declare them (convert_to_functional sets them).
    value_network: TensorDictModule
    value_network_params: TensorDictParams
    target_value_network_params: TensorDictParams

    def __init__(
        self, actor: nn.Module, qnet: nn.Module, loss_function: str, gamma: float
    ) -> None:
        super().__init__()
        path = next((name for name, m in actor.named_modules() if m is qnet), None)
        if path is None:
            raise ValueError("DoubleDQNLoss: qnet must be a module of actor")
        self.convert_to_functional(actor, "value_network", create_target_params=True)
        target_actor = copy.deepcopy(actor)
        # The copy's tensors become the target parameters themselves (shared
        # storage): the target updaters write into them in place.
        self.target_value_network_params.to_module(target_actor)
        # Kept out of the module tree: parameters() stays DQNLoss's.
        self._target_actor = (target_actor,)
        self._nets = (qnet, target_actor.get_submodule(path))
        self.loss_function = loss_function
        # A float32 tensor, as torchrl's TD(0) estimator holds it.
        self.register_buffer("gamma", torch.tensor(gamma))
        self.in_keys = list(_LOSS_KEYS)
        self.out_keys = ["loss"]

    def _apply(self, fn: Any, *args: Any, **kwargs: Any) -> DoubleDQNLoss:
        # A move or cast (.to, .double, ...) gives the target parameters new
        # tensors: bind them into the target network again.
        out = super()._apply(fn, *args, **kwargs)
        if hasattr(self, "_target_actor"):
            self.target_value_network_params.to_module(self._target_actor[0])
        return out

    def loss(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        next_obs: torch.Tensor,
        reward: torch.Tensor,
        terminated: torch.Tensor,
    ) -> torch.Tensor:
        """The mean TD loss of a batch: (B, d), (B,), (B, d), (B, 1), (B, 1)."""
        online, target = self._nets
        pred = online(obs).gather(-1, action.unsqueeze(-1)).squeeze(-1)
        with torch.no_grad():
            next_action = online(next_obs).argmax(-1, keepdim=True)
            next_value = target(next_obs).gather(-1, next_action)
            not_terminated = (~terminated).int()
            value = (reward + self.gamma * not_terminated * next_value).squeeze(-1)
        return distance_loss(pred, value, self.loss_function).mean()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The loss as torchrl calls it: ``{"loss": ...}`` of a sampled batch."""
        return TensorDict(loss=self.loss(*loss_tensors(tensordict)))


#: What :meth:`DoubleDQNLoss.loss` reads of a sampled batch, in its order.
_LOSS_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "terminated"),
)


def loss_tensors(sample: TensorDictBase) -> tuple[torch.Tensor, ...]:
    """What the loss reads of a sampled batch, in :meth:`DoubleDQNLoss.loss` order."""
    return tuple(sample[key] for key in _LOSS_KEYS)
