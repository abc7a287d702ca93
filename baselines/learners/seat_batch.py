"""Seat policies acting for many worlds at once, each episode's draws its own.

Evaluation protocol 2 (:data:`PROTOCOL`) runs a row's test episodes through
batched worlds (:func:`baselines.scoring.batched.evaluate`): every world is
reset with its episode's explicit seed, and the policy acts once per step for
all worlds. A policy that draws random numbers (PPO sampling its actions, an
epsilon-greedy Double DQN, the ``random`` heuristic) draws them from a
generator of the *episode*, seeded by :func:`episode_seed` from the row's run
seed and the episode's reset seed, restarted whenever a world begins an
episode. So an episode's actions depend on its own seed only: a row is the
same for any number of worlds, any batching and any split over workers
(tested), and a deterministic policy's row is the one protocol 1 gives.

Protocol 1 (rows stored before this one; ``eval_protocol`` NULL) ran the
episodes one after another in a lone env, a sampled policy drawing from one
generator seeded by the run for all of them: its sampled rows are draws of the
same distribution, not the same draws.

:func:`seat_batch` wraps each kind of seat policy the studies make:

* a policy network (:class:`~baselines.learners.nets.TeamGreedyPolicy`: PPO
  and the team learners acting for one seat), greedy or sampling: one forward
  pass for all worlds, each world's row sampled with its own generator;
* a Q-network (:class:`~baselines.learners.nets.GreedyPolicy`: Double DQN,
  the imitation reference) and its epsilon-greedy form;
* a rule of the searched family (:class:`~baselines.scoring.rules.RulePolicy`),
  batched already;
* any other ``obs -> action`` callable (a hand-written heuristic, a
  registered learner's policy): one copy per world, whose generator is
  restarted per episode where it shows one (a ``reseed(seed)`` method, or a
  numpy ``rng`` attribute: the heuristics' ``random``); a callable with a
  hidden generator is on its own.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from baselines.common import derive_seed, world_config
from baselines.learners.nets import EpsilonGreedyPolicy, GreedyPolicy, TeamGreedyPolicy
from baselines.scoring.batched import WORLDS, EpisodeResult, evaluate
from baselines.scoring.rules import RulePolicy

#: The evaluation protocol of rows written with these adapters (module doc).
PROTOCOL = 2


def episode_seed(run_seed: int, reset_seed: int) -> int:
    """The seed of one episode's random draws: the run's and the episode's."""
    return derive_seed("episode", int(run_seed), int(reset_seed))


class SeatBatch:
    """What :func:`baselines.scoring.batched.evaluate` runs for B worlds.

    :meth:`begin` is called when world ``b`` starts the episode reset with
    ``reset_seed``; :meth:`act` maps (B, d) observations to (B,) actions.
    """

    def __init__(self, worlds: int, run_seed: int) -> None:
        self.run_seed = int(run_seed)

    def begin(self, world: int, reset_seed: int) -> None:
        """World ``world`` starts the episode of ``reset_seed``."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(B,) int64 actions."""
        raise NotImplementedError


class _NetBatch(SeatBatch):
    """A policy network: argmax, or a sample per world from its own generator."""

    def __init__(self, policy: TeamGreedyPolicy, worlds: int, run_seed: int) -> None:
        super().__init__(worlds, run_seed)
        # One thread: a study evaluates one row per core, and torch's own
        # threads on a batch of a few rows only contend with the other worker
        # (batched 8 worlds ran at 0.4-0.7x a lone env with 2, 1.3-1.7x with 1:
        # python -m benchmarks.bench_eval).
        torch.set_num_threads(1)
        self.net = policy.net
        self.sample = policy.mode == "sample"
        self.gens = [torch.Generator() for _ in range(worlds)]

    def begin(self, world: int, reset_seed: int) -> None:
        self.gens[world].manual_seed(episode_seed(self.run_seed, reset_seed))

    def act(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = self.net(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
            if not self.sample:
                return out.argmax(-1).numpy().astype(np.int64)
            probs = torch.softmax(out, -1)
            picks = [
                int(torch.multinomial(probs[b], 1, generator=self.gens[b]))
                for b in range(len(probs))
            ]
        return np.asarray(picks, dtype=np.int64)


class _QBatch(SeatBatch):
    """A Q-network's greedy action; with ``eps``, a random one per world's coin."""

    def __init__(
        self,
        policy: GreedyPolicy,
        worlds: int,
        run_seed: int,
        eps: float = 0.0,
        n_actions: int = 0,
    ) -> None:
        super().__init__(worlds, run_seed)
        self.policy = policy
        self.eps = float(eps)
        self.n_actions = int(n_actions)
        self.rngs = [np.random.default_rng(0) for _ in range(worlds)]

    def begin(self, world: int, reset_seed: int) -> None:
        self.rngs[world] = np.random.default_rng(
            episode_seed(self.run_seed, reset_seed)
        )

    def act(self, obs: np.ndarray) -> np.ndarray:
        actions = np.argmax(self.policy.q_values(obs), axis=1).astype(np.int64)
        if self.eps > 0:  # the coin, then the action, as EpsilonGreedyPolicy draws
            for b, rng in enumerate(self.rngs[: len(actions)]):
                if rng.random() < self.eps:
                    actions[b] = int(rng.integers(self.n_actions))
        return actions


class _RuleBatch(SeatBatch):
    """A rule of the searched family (deterministic, batched)."""

    def __init__(self, rule: RulePolicy, worlds: int, run_seed: int) -> None:
        super().__init__(worlds, run_seed)
        self.rule = rule

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.rule.act(obs)


class _CallBatch(SeatBatch):
    """Any per-observation callable: a copy per world, reseeded per episode."""

    def __init__(self, policy: Callable[[np.ndarray], Any], worlds: int, run_seed: int):
        super().__init__(worlds, run_seed)
        self.policies = [copy.deepcopy(policy) for _ in range(worlds)]

    def begin(self, world: int, reset_seed: int) -> None:
        policy = self.policies[world]
        seed = episode_seed(self.run_seed, reset_seed)
        reseed = getattr(policy, "reseed", None)
        if callable(reseed):
            reseed(seed)
        elif isinstance(getattr(policy, "rng", None), np.random.Generator):
            policy.rng = np.random.default_rng(seed)  # type: ignore[attr-defined]

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(
            [int(p(row)) for p, row in zip(self.policies, obs, strict=False)],
            dtype=np.int64,
        )


def seat_batch(policy: Any, worlds: int, run_seed: int) -> SeatBatch:
    """``policy`` acting for ``worlds`` worlds (module doc for the kinds).

    ``policy`` is any seat policy (``obs -> action``).

    Raises:
        TypeError: ``policy`` is not callable.
    """
    if isinstance(policy, TeamGreedyPolicy):
        return _NetBatch(policy, worlds, run_seed)
    if isinstance(policy, EpsilonGreedyPolicy):
        return _QBatch(policy.greedy, worlds, run_seed, policy.eps, policy.n_actions)
    if isinstance(policy, GreedyPolicy):
        return _QBatch(policy, worlds, run_seed)
    if isinstance(policy, RulePolicy):
        return _RuleBatch(policy, worlds, run_seed)
    if callable(policy):
        return _CallBatch(policy, worlds, run_seed)
    raise TypeError(f"a seat policy maps an observation to an action: got {policy!r}")


def run_episodes(
    policy: Any,
    fields: dict[str, Any],
    episodes: int,
    seed: int,
    run_seed: int,
    worlds: int = WORLDS,
) -> list[EpisodeResult]:
    """A row's test under protocol 2: episode i reset with ``seed + i``.

    ``fields`` are the world's env fields (setup, task, split, sensing,
    observation...); ``policy`` any kind :func:`seat_batch` takes; its draws
    start from ``run_seed`` and each episode's seed.
    """
    config = world_config(fields)
    batch = seat_batch(policy, max(1, min(worlds, episodes)), run_seed)
    return evaluate(batch, config, range(seed, seed + episodes), worlds=worlds)


__all__ = [
    "PROTOCOL",
    "SeatBatch",
    "episode_seed",
    "run_episodes",
    "seat_batch",
]
