"""How episodes ended, as the results tables count them.

The outcome columns every results table carries (success, then each way an
episode fails), their counts and training-log rates from outcome codes, and
the checks that a row's counts agree with its episodes' codes.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from segswarm.sim.outcomes import Outcome

# The results tables' outcome columns, in code order: success, then every way
# an episode can fail (collision, lost, captured - a loss among other groups -,
# the timeout and an obstacle contact).
OUTCOME_COLUMNS = tuple(o.label for o in Outcome if o is not Outcome.RUNNING)
FAILURE_COLUMNS = OUTCOME_COLUMNS[1:]
# Outcome columns added after databases were written without them: an older
# row (the column absent, or NULL after ALTER TABLE) holds 0 such episodes -
# the code did not exist, and the maps that can produce it neither.
LATER_OUTCOME_COLUMNS = ("obstacle",)
OUTCOME_DEFAULTS = dict.fromkeys(LATER_OUTCOME_COLUMNS, 0)


def outcome_column_type(name: str) -> str:
    """The SQL type of outcome column ``name`` (later ones default to 0)."""
    return "INTEGER DEFAULT 0" if name in OUTCOME_DEFAULTS else "INTEGER"


def outcome_counts(codes: Iterable[int] | np.ndarray) -> dict[str, int]:
    """How many of ``codes`` (any shape) end each way, by column name."""
    arr = np.asarray(codes if isinstance(codes, np.ndarray) else list(codes))
    arr = arr.astype(np.int64).ravel()
    return {
        o.label: int(np.count_nonzero(arr == o))
        for o in Outcome
        if o is not Outcome.RUNNING
    }


def outcome_rates(codes: Iterable[int] | np.ndarray) -> dict[str, float]:
    """Training-log rates of finished episodes: ``success_rate``, ``lost_rate``...

    ``lost_rate`` counts every loss, captured ones included (a captured robot
    is a lost one that other groups surround); ``captured_rate`` is that part of
    it. A timeout is neither a loss nor a collision; ``obstacle_rate`` counts
    contacts with a map's obstacles (0 on the empty map).
    """
    counts = outcome_counts(codes)
    n = sum(counts.values())

    def rate(k: int) -> float:
        return k / n if n else float("nan")

    return {
        "success_rate": rate(counts["success"]),
        "collision_rate": rate(counts["collision"]),
        "lost_rate": rate(counts["lost"] + counts["captured"]),
        "captured_rate": rate(counts["captured"]),
        "timeout_rate": rate(counts["timeout"]),
        "obstacle_rate": rate(counts["obstacle"]),
    }


def outcome_row_problems(
    row: Mapping[str, Any], total: int, codes: Iterable[int]
) -> list[str]:
    """Why a row's outcome counts disagree with ``total`` episodes and their codes.

    Args:
        row: The row, with an integer per outcome column.
        total: The episodes (or learner-episodes) the counts must add up to.
        codes: Every episode's outcome code, as the row's ``outcomes`` lists them.
    """
    counts = {k: row[k] for k in OUTCOME_COLUMNS}
    out = [f"{k} is negative ({v})" for k, v in counts.items() if v < 0]
    if counts["success"] > total:
        out.append(f"success {counts['success']} > {total} episodes")
    if sum(counts.values()) != total:
        out.append(f"outcome counts sum to {sum(counts.values())}, not {total}")
    codes = list(codes)
    valid = {int(o) for o in Outcome if o is not Outcome.RUNNING}
    if any(type(c) is not int or c not in valid for c in codes):
        out.append(f"outcomes holds codes other than {sorted(valid)}")
    elif len(codes) != total:
        out.append(f"outcomes lists {len(codes)} codes, not {total}")
    elif outcome_counts(codes) != counts:
        out.append("outcomes disagrees with the outcome counts")
    return out


def outcome_list_problems(row: Mapping[str, Any], total: int) -> list[str]:
    """Why a row's ``outcomes`` (a JSON list of codes) disagree with its counts."""
    try:
        codes = parse_outcomes(row["outcomes"])
    except ValueError as err:
        return [str(err)]
    if not isinstance(codes, list):
        return ["outcomes is not a list"]
    return outcome_row_problems(row, total, codes)


def negative_columns(row: Mapping[str, Any], names: Iterable[str]) -> list[str]:
    """``"NAME is negative"`` for each of ``names`` set below zero in ``row``."""
    return [
        f"{n} is negative ({row[n]})"
        for n in names
        if row.get(n) is not None and row[n] < 0
    ]


def parse_outcomes(text: str) -> Any:
    """The JSON of a row's ``outcomes``; ``ValueError`` when it is malformed."""
    try:
        return json.loads(text)
    except (TypeError, ValueError) as err:
        raise ValueError(f"outcomes is not JSON ({err})") from None
