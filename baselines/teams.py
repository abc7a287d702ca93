"""What the multi-agent baselines share: teams, rollouts, masks, targets.

A *team* is k learners placed in a setup by a placement rule (``5x2/k2/one-per-group``:
two groups of five robots, one learner in each). Training runs the team's worlds
with ``finished_agents="stay"`` - a fixed agent count, so every step has a row for
every learner - and records for each learner whether it *acted* at that step
(``active``). Everything a learner does after it finished (its frozen
observation, its zero reward) is masked out of every loss, and every target stops
at its own end: :func:`q_targets` and :func:`masked_gae` are the two places where
that happens, and ``tests/baselines/test_marl_common.py`` checks both on a constructed
episode.

Rollouts run torchrl's ``Collector`` over
:class:`baselines.learners.torchrl_env.TeamTorchEnv`: B team worlds of one
:class:`segswarm.vector.SegregationVectorEnv` per env step, the policy
evaluated once for all B·k learners. Neither ``PettingZooWrapper`` (per-agent
Python work on every step: ~620 env steps/s against ~2,900 for the bare env on
5x2/k2) nor the home-made loop over one ParallelEnv this module had before can
keep up with it. Collection alone, 5x2/k2, epsilon-greedy Q-network, frames
(world steps) per CPU-second of the process, 2 shared cores at load ~5.5: the
home-made loop 1,440; Collector + TeamTorchEnv 745 with one world (torchrl's
fixed cost per step, unshared), 2,330 with 8, 2,600 with 16, 3,090 with 32 and
2,990 with 64. :func:`team_transitions` turns a batch into the flat rows the
losses read (``tests/test_finished_agents.py`` runs the wrapper on the same env
to pin what the keys mean).

Evaluation lives in :mod:`baselines.scoring.team_evaluate`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

import segswarm
from baselines.common import Setup
from segswarm.config import LEARNER_PLACEMENTS

# -- teams ----------------------------------------------------------------------


@dataclass(frozen=True)
class Team:
    """k learners in a setup, placed by a rule: ``"5x2/k2/one-per-group"``."""

    setup: Setup
    learners: int
    placement: str = "one-per-group"

    def __post_init__(self) -> None:
        """Validate (the env config validates the rest when it is built)."""
        if self.placement not in LEARNER_PLACEMENTS:
            raise ValueError(
                f"placement must be one of {LEARNER_PLACEMENTS}: {self.placement!r}"
            )
        n = self.setup.robots * self.setup.groups
        if not 1 <= self.learners <= n:
            raise ValueError(f"learners must be in [1, {n}] for {self.setup.name}")

    @property
    def name(self) -> str:
        """``"{setup}/k{learners}/{placement}"``."""
        return f"{self.setup.name}/k{self.learners}/{self.placement}"

    @property
    def label(self) -> str:
        """The display name, ``"5r×2g/k2/one-per-group"``."""
        return f"{self.setup.label}/k{self.learners}/{self.placement}"

    @classmethod
    def parse(cls, text: str) -> Team:
        """Parse ``"5x2/k2/one-per-group"`` (placement optional)."""
        m = re.fullmatch(r"\s*([^/]+)/k(\d+)(?:/([a-z-]+))?\s*", text)
        if m is None:
            raise ValueError(
                "a team is SETUP/kK[/PLACEMENT], e.g. '5r×2g/k2/one-per-group': "
                f"{text!r}"
            )
        return cls(
            Setup.parse(m.group(1)), int(m.group(2)), m.group(3) or "one-per-group"
        )

    def env_fields(self) -> dict[str, Any]:
        """The env config fields this team fixes."""
        return {
            **self.setup.env_fields(),
            "n_learners": self.learners,
            "learner_placement": self.placement,
        }


def make_team_env(team: Team, **fields: Any) -> segswarm.SegregationEnv:
    """The native ParallelEnv of ``team`` with a fixed agent count ("stay")."""
    return segswarm.parallel_env(
        **{**team.env_fields(), **fields, "finished_agents": "stay"}
    )


# -- rollouts --------------------------------------------------------------------


def team_transitions(data: Any) -> Any:
    """A team collector batch as rows (``TeamTorchEnv``'s, any batch shape).

    ``data`` has any batch shape (the collector's is (worlds, steps)); the
    result is one row per world step, with the flat keys every loss here reads:
    ``observation`` (N, k, d), ``state`` (N, S), ``action`` (N, k), ``active``
    (N, k) - the learner acts at this step -, and under ``next``:
    ``observation``, ``state``, ``reward`` (N, k), ``terminated`` (N, k) - the
    learner's episode ended here for good (success, collision, lost) -,
    ``truncated`` (N, k) - it ended at ``max_steps`` -, ``active`` (N, k) - it
    acts at the next step (false after its end and after the episode's) -,
    ``done`` (N,) - the episode is over -, and ``outcome`` and
    ``episode_reward`` (N, k): each learner's outcome code and return so far.
    """
    from tensordict import TensorDict

    d = data.reshape(-1)
    n = d.batch_size
    lrn, nxt = d.get("learner"), d.get("next")
    nlrn = nxt.get("learner")
    return TensorDict(
        {
            "observation": lrn.get("observation"),
            "state": d.get("state"),
            "action": lrn.get("action"),
            "active": lrn.get("active"),
            "next": TensorDict(
                {
                    "observation": nlrn.get("observation"),
                    "state": nxt.get("state"),
                    "reward": nlrn.get("reward"),
                    "terminated": nlrn.get("terminated"),
                    "truncated": nlrn.get("truncated"),
                    "active": nlrn.get("active"),
                    "done": nxt.get("done").squeeze(-1),
                    "outcome": nlrn.get("outcome"),
                    "episode_reward": nlrn.get("episode_reward"),
                },
                batch_size=n,
            ),
        },
        batch_size=n,
    )


def finished_episodes(rows: Any) -> tuple[list[list[int]], list[list[float]]]:
    """The outcome codes and returns, per learner, of the episodes in ``rows``.

    ``rows`` is :func:`team_transitions`' result; an episode counts at the row
    where it ends.
    """
    done = rows["next", "done"]
    return (
        rows["next", "outcome"][done].tolist(),
        rows["next", "episode_reward"][done].tolist(),
    )


# -- masked targets -----------------------------------------------------------------


def q_targets(
    reward: Any,
    terminated: Any,
    active: Any,
    next_value: Any,
    gamma: float,
    mixer: Callable[[Any], Any] | None = None,
) -> Any:
    """One-step Double-DQN targets that never reach past a learner's own end.

    Args:
        reward: (B, k) rewards (0 where not active).
        terminated: (B, k) the learner's episode ended here (no bootstrap).
        active: (B, k) the learner acted in this transition.
        next_value: (B, k) target-network value of each learner's next
            observation (at the online network's greedy action).
        gamma: Discount.
        mixer: ``None`` for independent targets; else ``mixer(values (B, k)) ->
            (B,)`` mixes the bootstrapped next values into the team's (VDN: the
            sum; QMIX: the target mixer on the next state).

    Returns:
        (B, k) per-learner targets (meaningful where ``active``) or, with a mixer,
        (B,) team targets: the sum of the active learners' rewards plus the mixed
        next values of the learners that go on (acted and did not terminate; a
        timeout bootstraps). A transition where no learner goes on bootstraps
        nothing, whatever the mixer's bias.
    """
    import torch

    go_on = (active & ~terminated).to(next_value.dtype)
    if mixer is None:
        return reward + gamma * go_on * next_value
    team_reward = (reward * active.to(reward.dtype)).sum(-1)
    any_on = (go_on.sum(-1) > 0).to(next_value.dtype)
    mixed = mixer(next_value * go_on)
    return team_reward + gamma * any_on * torch.as_tensor(mixed).reshape(
        team_reward.shape
    )


def masked_gae(
    reward: np.ndarray,
    value: np.ndarray,
    next_value: np.ndarray,
    terminated: np.ndarray,
    active: np.ndarray,
    next_active: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates per learner over a batch of rows.

    All arrays are (T, ...) in time order: (T, k), or (T, worlds, k) for a
    batch of worlds stepped together. A learner's advantage at row t
    accumulates over the following rows only while it keeps acting in the same
    episode (``next_active``); a terminal row bootstraps nothing, a timeout row
    bootstraps ``next_value``. Rows where the learner does not act get advantage
    and return 0 (and must be masked out of the loss).

    Returns:
        ``(advantages, returns)``, each shaped as ``reward``; returns =
        advantages + values.
    """
    T = reward.shape[0]
    adv = np.zeros_like(reward, dtype=np.float64)
    last = np.zeros(reward.shape[1:], dtype=np.float64)
    for t in range(T - 1, -1, -1):
        boot = np.where(terminated[t], 0.0, next_value[t])
        delta = reward[t] + gamma * boot - value[t]
        cont = next_active[t].astype(np.float64)
        last = delta + gamma * lam * cont * last
        last = np.where(active[t], last, 0.0)
        adv[t] = last
    ret = np.where(active, adv + value, 0.0)
    return adv.astype(np.float32), ret.astype(np.float32)
