"""Learners' repetitions paired with the searched floor's, on the same episodes.

The floor's repetition r ran on the same test episodes as repetition r of every
learner of the suite's presets (the test seeds depend on the base seed, the
repetition, the cell and the split only), so each learner repetition pairs
with the floor's; :func:`pairings` checks it row by row. The confirmatory page
(:mod:`baselines.studies.suite.confirm`) tests and shows the pairs.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.learners import is_learner
from baselines.scoring.stats import probability_of_improvement, signed_rank_p
from baselines.studies.suite.presets import STANDARD

FLOOR = "rule-search"
#: Policies measured as references, never in the confirmatory family: the
#: scripted policy imitated from the learner's observation (DAgger).
REFERENCES = ("imitation",)


@dataclass(frozen=True)
class Pairing:
    """One learner's repetitions paired with the floor's on one cell.

    Attributes:
        task: Task name.
        setup: Setup key.
        learner: The learner.
        repetitions: The repetitions both have, in order.
        learner_rates: The learner's success rate per repetition.
        floor_rates: The floor's success rate per repetition (same episodes).
    """

    task: str
    setup: str
    learner: str
    repetitions: tuple[int, ...]
    learner_rates: tuple[float, ...]
    floor_rates: tuple[float, ...]

    @property
    def p(self) -> float:
        """One-sided signed-rank p of "learner > floor" (NaN with no pair)."""
        if not self.repetitions:
            return math.nan
        diff = np.subtract(self.learner_rates, self.floor_rates)
        return signed_rank_p(diff, "greater")

    @property
    def improvement(self) -> float:
        """P(learner > floor) over the repetitions (Agarwal et al.)."""
        return probability_of_improvement(
            list(self.learner_rates), list(self.floor_rates)
        )


def label(row: Mapping[str, Any], plain: Iterable[str] = STANDARD) -> str:
    """A row's policy; a learner's with its preset where that is not ``plain``."""
    preset = row.get("preset", "")
    if preset and preset not in plain and is_learner(row["policy"]):
        return f"{row['policy']} ({preset})"
    return str(row["policy"])


def rate(row: Mapping[str, Any]) -> float:
    """A row's success rate."""
    return float(row["success"]) / float(row["episodes"])


def pairings(
    floor_rows: Sequence[Mapping[str, Any]],
    rows: Sequence[Mapping[str, Any]],
    cells: Iterable[tuple[str, str]],
    plain: Iterable[str] = STANDARD,
) -> list[Pairing]:
    """Every learner of ``rows`` paired with the floor of ``floor_rows``, per cell.

    Only the scoring split counts; a repetition pairs only where both ran on
    the same first episode seed (a ``ValueError`` names the row otherwise).
    """
    floor = {
        (r["task"], r["setup"], r["repetition"]): r
        for r in floor_rows
        if r["policy"] == FLOOR and r["split"] == "test"
    }
    by_learner: dict[tuple[str, str, str], dict[int, Mapping[str, Any]]] = defaultdict(
        dict
    )
    # A learner of a preset outside the standard suite (an ablation) is its own
    # entry of the family: "ppo (kickstart-ppo)".
    for r in rows:
        if (
            r["split"] == "test"
            and is_learner(r["policy"])
            and r["policy"] != FLOOR
            and r["policy"] not in REFERENCES
        ):
            by_learner[(r["task"], r["setup"], label(r, plain))][r["repetition"]] = r
    out = []
    for task, setup in cells:
        learners = sorted(ln for t, s, ln in by_learner if (t, s) == (task, setup))
        for learner in learners:
            mine = by_learner[(task, setup, learner)]
            reps = tuple(sorted(k for k in mine if (task, setup, k) in floor))
            for rep in reps:
                a, b = mine[rep], floor[(task, setup, rep)]
                if a["eval_seed"] != b["eval_seed"] or a["episodes"] != b["episodes"]:
                    raise ValueError(
                        f"{learner} {task} {setup} repetition {rep}: its episodes "
                        f"(seed {a['eval_seed']}, {a['episodes']}) are not the "
                        f"floor's (seed {b['eval_seed']}, {b['episodes']})"
                    )
            out.append(
                Pairing(
                    task,
                    setup,
                    learner,
                    reps,
                    tuple(rate(mine[k]) for k in reps),
                    tuple(rate(floor[(task, setup, k)]) for k in reps),
                )
            )
    return out


__all__ = ["FLOOR", "REFERENCES", "Pairing", "label", "pairings", "rate"]
