"""Tables more than one study writes: the single-learner runs table.

``runs`` holds the paper study's rows (:mod:`baselines.studies.paper.study`):
one per (preset, training setup, repetition, test setup, sensing, policy). The
multi-agent study's databases have always carried it too (empty), so that one
file can hold both studies; both studies import it from here, neither from the
other.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from baselines.engine.results import (
    EVALUATION_COLUMNS,
    MEAN_COLUMNS,
    OUTCOME_COUNT_COLUMNS,
    TRAINING_COLUMNS,
    Table,
)
from baselines.learners import is_learner
from baselines.scoring.evaluate import SUMMARY_COLUMNS
from baselines.scoring.outcomes import (
    OUTCOME_DEFAULTS,
    negative_columns,
    outcome_list_problems,
)


def check_run(row: Mapping[str, Any]) -> list[str]:
    """Why a ``runs`` row is inconsistent (its columns are there, of their types)."""
    n = row["episodes"]
    if n < 1:
        return [f"episodes is {n}"]
    out = negative_columns(
        row,
        (
            "repetition",
            "mean_steps",
            "mean_segregated",
            "explored_states",
            "train_frames",
            "train_seconds",
            "train_fps",
            "eval_seconds",
        ),
    )
    if row["mean_segregated"] > 1 + 1e-9:
        out.append(f"mean_segregated {row['mean_segregated']} > 1")
    if is_learner(row["policy"]):  # the paper's failure analysis counts states
        out += [
            f"{k} NULL"
            for k in ("explored_states", "train_frames")
            if row.get(k) is None
        ]
    return out + outcome_list_problems(row, n)


RUNS = Table(
    name="runs",
    columns=(
        ("preset", "TEXT NOT NULL"),
        ("train_setup", "TEXT NOT NULL"),
        ("repetition", "INTEGER NOT NULL"),
        ("test_setup", "TEXT NOT NULL"),
        ("sensing", "TEXT NOT NULL"),
        ("policy", "TEXT NOT NULL"),
        ("episodes", "INTEGER"),
        *OUTCOME_COUNT_COLUMNS,
        *MEAN_COLUMNS,
        ("explored_states", "INTEGER"),
        *TRAINING_COLUMNS,
        *EVALUATION_COLUMNS,  # outcomes: a JSON list, every episode's outcome code
    ),
    key=("preset", "train_setup", "repetition", "test_setup", "sensing", "policy"),
    required=(*SUMMARY_COLUMNS, "eval_seed", "outcomes"),
    check=check_run,
    defaults=OUTCOME_DEFAULTS,
)
