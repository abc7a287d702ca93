"""What the multi-agent baselines share: teams, rollouts, masks, targets.

A *team* is k learners placed in a setup by a placement rule (``5x2/k2/one-per-group``:
two groups of five robots, one learner in each). Training runs the native
ParallelEnv with ``finished_agents="stay"`` - a fixed agent count, so every step has
a row for every learner - and records for each learner whether it *acted* at that
step (``active``). Everything a learner does after it finished (its frozen
observation, its zero reward) is masked out of every loss, and every target stops
at its own end: :func:`q_targets` and :func:`masked_gae` are the two places where
that happens, and ``tests/baselines/test_marl_common.py`` checks both on a constructed
episode.

The rollout loop is ours rather than torchrl's ``Collector`` over
``PettingZooWrapper``: on 5x2 with two learners the wrapper steps at ~540 env
steps/s against ~2,350 for the bare env (2 cores), and the learners' networks are
tiny. The batches are torchrl ``TensorDict``s with the same meaning as the
wrapper's keys (``tests/test_finished_agents.py`` runs the wrapper on the same env).

Evaluation lives in :mod:`baselines.marl_evaluate`.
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
from segswarm.sim.metrics import is_segregated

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


def flat_state(env: segswarm.SegregationEnv) -> np.ndarray:
    """``env.state()`` flattened (n * (4 + groups),), float32: the critics' input."""
    return env.state().reshape(-1)


# -- rollouts --------------------------------------------------------------------


class TeamRollout:
    """Steps one team env under a policy, episode after episode, into batches.

    Each call of :meth:`collect` returns ``steps`` rows (a TensorDict with batch
    size ``[steps]``) and carries the running episode over to the next call.

    Keys: ``observation`` (T, k, d), ``state`` (T, S), ``action`` (T, k),
    ``active`` (T, k) - the learner acts at this step -, and under ``next``:
    ``observation``, ``state``, ``reward`` (T, k), ``terminated`` (T, k) - the
    learner's episode ended here for good (success, collision, lost) -,
    ``truncated`` (T, k) - it ended at ``max_steps`` -, ``active`` (T, k) - it
    acts at the next row (false after its end and after the episode's) -, and
    ``done`` (T,) - the episode is over.
    """

    def __init__(
        self,
        env: segswarm.SegregationEnv,
        seed: int,
        options: dict[str, Any] | None = None,
    ) -> None:
        self.env = env
        self.agents = list(env.possible_agents)
        self.k = len(self.agents)
        self._options = options  # reset options of every episode (tests build scenes)
        self._obs, self._state = self._reset(seed)
        self._active = np.ones(self.k, dtype=bool)
        self._ret = np.zeros(self.k)
        self._seg = 0
        self._steps = 0
        self.episodes: list[dict[str, Any]] = []  # finished episodes' summaries

    def _reset(self, seed: int | None) -> tuple[np.ndarray, np.ndarray]:
        obs, _ = self.env.reset(seed=seed, options=self._options)
        return np.stack([obs[a] for a in self.agents]), flat_state(self.env)

    def collect(
        self, steps: int, policy: Callable[[np.ndarray, np.ndarray], np.ndarray]
    ) -> Any:
        """``steps`` rows under ``policy(obs (k, d), state (S,)) -> actions (k,)``."""
        import torch
        from tensordict import TensorDict

        k, d = self.k, self._obs.shape[1]
        s_dim = self._state.shape[0]
        buf: dict[str, np.ndarray] = {
            "observation": np.zeros((steps, k, d), np.float32),
            "state": np.zeros((steps, s_dim), np.float32),
            "action": np.zeros((steps, k), np.int64),
            "active": np.zeros((steps, k), bool),
            "n_observation": np.zeros((steps, k, d), np.float32),
            "n_state": np.zeros((steps, s_dim), np.float32),
            "reward": np.zeros((steps, k), np.float32),
            "terminated": np.zeros((steps, k), bool),
            "truncated": np.zeros((steps, k), bool),
            "n_active": np.zeros((steps, k), bool),
            "done": np.zeros(steps, bool),
        }
        env = self.env
        for t in range(steps):
            act = np.asarray(policy(self._obs, self._state), dtype=np.int64)
            obs, rew, term, trunc, info = env.step(
                {a: int(act[i]) for i, a in enumerate(self.agents) if self._active[i]}
            )
            n_obs = np.stack([obs[a] for a in self.agents])
            r = np.array([rew[a] for a in self.agents], dtype=np.float32)
            te = np.array([term[a] for a in self.agents]) & self._active
            tr = np.array([trunc[a] for a in self.agents]) & self._active
            over = env.episode_over
            n_state = flat_state(env)
            buf["observation"][t] = self._obs
            buf["state"][t] = self._state
            buf["action"][t] = act
            buf["active"][t] = self._active
            buf["n_observation"][t] = n_obs
            buf["n_state"][t] = n_state
            buf["reward"][t] = np.where(self._active, r, 0.0)
            buf["terminated"][t] = te
            buf["truncated"][t] = tr
            nxt = self._active & ~te & ~tr & (not over)
            buf["n_active"][t] = nxt
            buf["done"][t] = over
            self._ret += np.where(self._active, r, 0.0)
            self._steps += 1
            self._seg += int(
                is_segregated(env.positions, env.groups, env.config.n_groups)
            )
            if over:
                self.episodes.append(
                    {
                        "outcomes": [int(info[a]["outcome"]) for a in self.agents],
                        "returns": self._ret.tolist(),
                        "steps": self._steps,
                        "segregated": self._seg / self._steps,
                    }
                )
                self._obs, self._state = self._reset(None)
                self._active = np.ones(self.k, dtype=bool)
                self._ret = np.zeros(self.k)
                self._seg = self._steps = 0
            else:
                self._obs, self._state, self._active = n_obs, n_state, nxt
        nxt_keys = {
            "observation": buf.pop("n_observation"),
            "state": buf.pop("n_state"),
            "active": buf.pop("n_active"),
            "reward": buf.pop("reward"),
            "terminated": buf.pop("terminated"),
            "truncated": buf.pop("truncated"),
            "done": buf.pop("done"),
        }
        root = {key: torch.from_numpy(v) for key, v in buf.items()}
        root["next"] = TensorDict(
            {key: torch.from_numpy(v) for key, v in nxt_keys.items()},
            batch_size=[steps],
        )
        return TensorDict(root, batch_size=[steps])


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

    All arrays are (T, k) in time order. A learner's advantage at row t
    accumulates over the following rows only while it keeps acting in the same
    episode (``next_active``); a terminal row bootstraps nothing, a timeout row
    bootstraps ``next_value``. Rows where the learner does not act get advantage
    and return 0 (and must be masked out of the loss).

    Returns:
        ``(advantages, returns)``, each (T, k); returns = advantages + values.
    """
    T = reward.shape[0]
    adv = np.zeros_like(reward, dtype=np.float64)
    last = np.zeros(reward.shape[1], dtype=np.float64)
    for t in range(T - 1, -1, -1):
        boot = np.where(terminated[t], 0.0, next_value[t])
        delta = reward[t] + gamma * boot - value[t]
        cont = next_active[t].astype(np.float64)
        last = delta + gamma * lam * cont * last
        last = np.where(active[t], last, 0.0)
        adv[t] = last
    ret = np.where(active, adv + value, 0.0)
    return adv.astype(np.float32), ret.astype(np.float32)
