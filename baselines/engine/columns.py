"""The columns every study's results table shares, and the env's code version.

Re-exported by :mod:`baselines.engine.results`, where they were first defined.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from pathlib import Path
from typing import Any

from baselines.scoring.outcomes import OUTCOME_COLUMNS, outcome_column_type

#: One count per way an episode ends (an outcome added later defaults to 0).
OUTCOME_COUNT_COLUMNS = tuple(
    (name, outcome_column_type(name)) for name in OUTCOME_COLUMNS
)


#: The means over the row's episodes.
MEAN_COLUMNS = (
    ("mean_steps", "REAL"),
    ("mean_return", "REAL"),
    ("mean_segregated", "REAL"),
)


#: What training the row's learner took (NULL for a policy that does not learn).
TRAINING_COLUMNS = (
    ("train_frames", "INTEGER"),
    ("train_seconds", "REAL"),
    ("train_fps", "REAL"),
)


#: How the row was evaluated and recorded (:func:`evaluation_cells`).
EVALUATION_COLUMNS = (
    ("eval_seconds", "REAL"),
    ("eval_seed", "INTEGER"),
    ("outcomes", "TEXT"),  # JSON: the outcome codes (each study says of what)
    ("created", "REAL"),
    ("env_version", "TEXT"),  # segswarm version + hash of its sources
    # How the episodes ran: 1 one after another, a run-wide generator for a
    # sampled policy's draws; 2 batched, each episode's draws its own
    # (baselines.learners.seat_batch). NULL: a row stored before the column, 1.
    ("eval_protocol", "INTEGER"),
)


def evaluation_cells(
    t0: float, seed: int, outcomes: Any, version: str, protocol: int = 1
) -> dict[str, Any]:
    """A row's :data:`EVALUATION_COLUMNS`: the test started at ``t0`` (perf counter).

    ``outcomes`` is stored as JSON; ``version`` is :func:`env_version`;
    ``protocol`` the evaluation protocol (the column's comment).
    """
    return {
        "eval_seconds": time.perf_counter() - t0,
        "eval_seed": seed,
        "outcomes": json.dumps(outcomes),
        "created": time.time(),
        "env_version": version,
        "eval_protocol": protocol,
    }


@functools.cache
def env_version() -> str:
    """The segswarm version and a hash of its sources, once per process.

    The env and its scripted swarm may change between runs of a long grid; the
    hash in every row shows which rows were computed with the same code (a
    process keeps the modules it imported first, so it hashes once).
    """
    import segswarm

    root = Path(segswarm.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return f"{segswarm.__version__}+{digest.hexdigest()[:12]}"
