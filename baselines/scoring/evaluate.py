r"""Run a policy for K episodes on a setup and record how every episode ended.

A policy is any callable ``obs -> action`` for the learner's seat: a trained
learner (:func:`baselines.learners.nets.load_policy`), or a heuristic
(:mod:`baselines.scoring.heuristics`). Episodes are seeded ``seed, seed + 1, ...`` so
two policies evaluated with the same seed face the same initial scenes (common
random numbers: their difference has less variance than independent runs').

Example::

    python -m baselines evaluate --policy follow --setup 5x2 --episodes 20
    python -m baselines evaluate --policy segswarm/checkpoints/ddqn-5x1.pt \\
        --setup 10x1 --sensing global
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from baselines.common import Setup, make_gym_env
from baselines.scoring.outcomes import OUTCOME_COLUMNS, outcome_counts
from segswarm.sim.outcomes import Outcome


@dataclass(frozen=True)
class EpisodeRecord:
    """How one evaluation episode went.

    Attributes:
        seed: The episode's reset seed.
        outcome: The :class:`~segswarm.sim.outcomes.Outcome` code it ended with.
        steps: Control steps until the learner finished.
        ret: Undiscounted return.
        segregated: Fraction of steps the swarm was segregated (all pairs).
    """

    seed: int
    outcome: int
    steps: int
    ret: float
    segregated: float

    @property
    def outcome_name(self) -> str:
        """The outcome's name (``"success"``, ``"lost"``...)."""
        return Outcome(self.outcome).label


def evaluate(
    policy: Callable[[np.ndarray], int],
    setup: Setup,
    episodes: int,
    *,
    seed: int = 0,
    sensing: str = "local",
    observation: str = "paper",
    **fields: Any,
) -> list[EpisodeRecord]:
    """Run ``policy`` for ``episodes`` episodes of ``setup``.

    Args:
        policy: ``obs -> action`` for the learner.
        setup: Robots per group x groups.
        episodes: K.
        seed: Episode i is reset with seed ``seed + i``.
        sensing: ``"local"`` or ``"global"``.
        observation: What the policy reads: any env observation (``"paper"``,
            ``"paper+goal"``, either with ``"+obstacles"``).
        **fields: More env config fields.

    Returns:
        One record per episode.
    """
    env = make_gym_env(setup, sensing=sensing, observation=observation, **fields)
    records = []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            ret, steps, seg = 0.0, 0, 0
            done = False
            while not done:
                obs, rew, term, trunc, info = env.step(policy(obs))
                ret += float(rew)
                steps += 1
                seg += int(info["swarm_segregated"])
                done = bool(term or trunc)
            records.append(
                EpisodeRecord(
                    seed=seed + i,
                    outcome=int(info["outcome"]),
                    steps=steps,
                    ret=ret,
                    segregated=seg / max(steps, 1),
                )
            )
    finally:
        env.close()
    return records


class Recorded(Protocol):
    """What :func:`summarise` reads of an episode.

    An :class:`EpisodeRecord`, or a batched evaluation's
    :class:`~baselines.scoring.batched.EpisodeResult`.
    """

    @property
    def outcome(self) -> int:
        """The outcome code."""

    @property
    def steps(self) -> int:
        """Control steps."""

    @property
    def ret(self) -> float:
        """Undiscounted return."""

    @property
    def segregated(self) -> float:
        """Fraction of steps segregated."""


def summarise(records: Sequence[Recorded]) -> dict[str, Any]:
    """Counts per outcome and means of steps, return and segregated fraction."""
    n = len(records)
    out: dict[str, Any] = {"episodes": n}
    out.update(outcome_counts([r.outcome for r in records]))
    out["success_rate"] = out["success"] / n if n else float("nan")
    for key, attr in (("steps", "steps"), ("ret", "ret"), ("segregated", "segregated")):
        vals = [getattr(r, attr) for r in records]
        out[f"mean_{key}"] = float(np.mean(vals)) if vals else float("nan")
    return out


#: The result columns of a summary (:func:`summary_cells`), in table order.
SUMMARY_COLUMNS = (
    "episodes",
    *OUTCOME_COLUMNS,
    "mean_steps",
    "mean_return",
    "mean_segregated",
)


def summary_cells(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A results row's :data:`SUMMARY_COLUMNS` from :func:`summarise`'s summary."""
    return {
        "episodes": summary["episodes"],
        **{k: summary[k] for k in OUTCOME_COLUMNS},
        "mean_steps": summary["mean_steps"],
        "mean_return": summary["mean_ret"],
        "mean_segregated": summary["mean_segregated"],
    }
