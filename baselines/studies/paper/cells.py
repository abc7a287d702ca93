"""The single-learner study's rows pooled into cells, for its tables and figures.

A :class:`Cell` is one (train setup, test setup, sensing, policy) pooled over
the repetitions (:func:`aggregate`); :mod:`baselines.studies.paper.report` makes the
tables of them and :mod:`baselines.studies.paper.figures` the figures.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from baselines.common import Setup
from baselines.scoring.outcomes import FAILURE_COLUMNS, OUTCOME_DEFAULTS
from baselines.scoring.stats import wilson_interval
from baselines.studies.paper.study import NO_TRAINING


@dataclass
class Cell:
    """Pooled results of one (train setup, test setup, sensing, policy)."""

    train: str
    test: str
    sensing: str
    policy: str
    episodes: int = 0
    counts: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(FAILURE_COLUMNS, 0)
    )
    success: int = 0
    rep_rates: list[float] = field(default_factory=list)
    rep_success: dict[int, float] = field(default_factory=dict)  # rep -> rate
    explored: list[int] = field(default_factory=list)
    steps: list[float] = field(default_factory=list)
    segregated: list[float] = field(default_factory=list)
    fps: list[float] = field(default_factory=list)

    @property
    def label(self) -> str:
        """``"ddqn@5r×1g"``-style name of the policy and its training setup."""
        return (
            self.policy
            if self.train == NO_TRAINING
            else f"{self.policy}@{setup_label(self.train)}"
        )

    @property
    def kind(self) -> str:
        """``fixed``, ``extrapolation`` or ``heuristic``."""
        if self.train == NO_TRAINING:
            return "heuristic"
        return "fixed" if self.train == self.test else "extrapolation"

    @property
    def rate(self) -> float:
        """Pooled success rate."""
        return self.success / self.episodes if self.episodes else float("nan")

    @property
    def ci(self) -> tuple[float, float]:
        """99% Wilson interval."""
        return wilson_interval(self.success, self.episodes)

    def failure_rate(self, name: str) -> float:
        """Pooled rate of one failure cause."""
        return self.counts[name] / self.episodes if self.episodes else float("nan")


def aggregate(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str, str, str], Cell]:
    """Pool rows over repetitions."""
    cells: dict[tuple[str, str, str, str], Cell] = {}
    for r in rows:
        key = (r["train_setup"], r["test_setup"], r["sensing"], r["policy"])
        c = cells.setdefault(key, Cell(*key))
        c.episodes += r["episodes"]
        c.success += r["success"]
        for f in FAILURE_COLUMNS:
            # A later column an older row lacks counts its default (0).
            c.counts[f] += r[f] if f not in OUTCOME_DEFAULTS else r.get(f) or 0
        c.rep_rates.append(r["success"] / r["episodes"])
        c.rep_success[r["repetition"]] = r["success"] / r["episodes"]
        c.steps.append(r["mean_steps"])
        c.segregated.append(r["mean_segregated"])
        if r["explored_states"] is not None:
            c.explored.append(r["explored_states"])
        if r["train_fps"] is not None:
            c.fps.append(r["train_fps"])
    return cells


def shown_failures(cells: dict[tuple[str, str, str, str], Cell]) -> tuple[str, ...]:
    """The failure columns a report shows: a later outcome only where it occurs.

    An outcome column added after a study began (``obstacle``) is 0 in every
    older row; the tables and figures show it once some cell has one.
    """
    return tuple(
        f
        for f in FAILURE_COLUMNS
        if f not in OUTCOME_DEFAULTS or any(c.counts[f] for c in cells.values())
    )


def sorted_setups(names: Iterable[str]) -> list[str]:
    """Distinct setup keys in :func:`setup_order`."""
    return sorted(set(names), key=setup_order)


def setup_order(key: str) -> tuple[int, int]:
    """Numeric order of setup keys: by groups, then robots (5x1 before 10x1)."""
    s = Setup.parse(key)
    return (s.groups, s.robots)


def setup_label(name: str) -> str:
    """The display name (``10r×3g``) of a stored setup key."""
    return Setup.parse(name).label


__all__ = [
    "Cell",
    "aggregate",
    "setup_label",
    "setup_order",
    "shown_failures",
    "sorted_setups",
]
