"""Re-test kept learners: a preset's PPO learners tested again, acting another way.

The suite keeps every learner it trains (each learner row names its
checkpoint). :func:`retest` loads the PPO learners of a preset's rows and tests
each again on the row's own episodes - the same first seed, episode count,
task, setup and split - choosing its actions by ``mode``:

- ``"sample"``: as the study tests PPO, sampling its categorical policy with a
  generator seeded by its training seed (this reproduces the stored rows
  exactly; tested);
- ``"greedy"``: the policy's most probable action.

The new rows go into the same table under the preset ``<preset>@<mode>``, with
the original row's training columns and checkpoint. Every other row of those
tasks (Double DQN, the floor family, the ceilings: policies that do not
change) is copied there as it is, so ``<preset>@<mode>`` is a whole preset:
``python -m baselines.suite report --preset <preset>@<mode>`` writes its pages
(PPO acting by ``mode`` against the floor on the same episodes), and
``python -m baselines.suite ablation --base <preset> --variant <preset>@<mode>``
compares the two ways of acting, repetition by repetition. Rows already there
are kept (the command resumes). Command::

    python -m baselines.suite retest --db DB --preset suite --mode greedy
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.common import Setup
from baselines.evaluate import evaluate, summarise, summary_cells
from baselines.nets import load_checkpoint, team_policy_from_checkpoint
from baselines.results import (
    connect,
    env_version,
    evaluation_cells,
    read_rows,
    transaction,
)
from baselines.suite_study import SUITE_RUNS
from segswarm.tasks import get_task

MODES = ("greedy", "sample")


def retested_preset(preset: str, mode: str) -> str:
    """The preset name of ``preset``'s learners re-tested with ``mode``."""
    return f"{preset}@{mode}"


def retest_row(row: dict[str, Any], mode: str, folder: Path) -> dict[str, Any]:
    """One PPO learner row tested again with ``mode``, on the row's own episodes."""
    ckpt = load_checkpoint(folder / row["checkpoint"])
    seed = int(ckpt["config"]["seed"])
    # one observation in, an action out (a team of one)
    policy: Any = team_policy_from_checkpoint(ckpt, mode=mode, seed=seed)
    setup = row["setup"]
    env = get_task(row["task"]).env_fields(row["split"], setup)
    t0 = time.perf_counter()
    records = evaluate(
        policy,
        Setup.parse(setup),
        row["episodes"],
        seed=row["eval_seed"],
        **{
            **env,
            "sensing": ckpt["config"]["sensing"],
            "observation": ckpt["config"]["observation"],
        },
    )
    return {
        **row,
        "preset": retested_preset(row["preset"], mode),
        **summary_cells(summarise(records)),
        **evaluation_cells(
            t0, row["eval_seed"], [r.outcome for r in records], env_version()
        ),
    }


def retest(
    db: str | Path,
    preset: str,
    mode: str,
    tasks: Sequence[str] = (),
    folder: str | Path | None = None,
    progress: bool = True,
) -> int:
    """Re-test ``preset``'s PPO rows (of ``tasks``, or all) with ``mode``.

    Args:
        db: The results database; the new rows are written into it.
        preset: The preset whose learner rows are re-tested.
        mode: One of :data:`MODES`.
        tasks: Only these tasks' rows (empty: every task).
        folder: Where the rows' checkpoint paths start (default: the
            database's folder).
        progress: Print a line per row.

    Returns:
        The number of rows written, copies included (rows already there are
        skipped).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}: {mode!r}")
    mine = [
        r for r in read_rows(db, SUITE_RUNS, preset) if not tasks or r["task"] in tasks
    ]
    rows = [r for r in mine if r["policy"] == "ppo"]
    if not rows:
        raise ValueError(f"no PPO rows of preset {preset!r} in {db}")
    base = Path(folder) if folder is not None else Path(db).parent
    target = retested_preset(preset, mode)
    done = {
        SUITE_RUNS.key_of(r)[1:] for r in read_rows(db, SUITE_RUNS, target)
    }  # (task, setup, split, repetition, policy)
    written = 0
    con = connect(db, [SUITE_RUNS])
    try:  # the unchanged policies' rows, as they are
        with transaction(con):
            for row in mine:
                if row["policy"] != "ppo":
                    written += SUITE_RUNS.insert_over(
                        con, {**row, "preset": target}, frozenset()
                    )
    finally:
        con.close()
    for row in sorted(rows, key=lambda r: SUITE_RUNS.key_of(r)):
        if SUITE_RUNS.key_of(row)[1:] in done:
            continue
        new = retest_row(row, mode, base)
        problems = SUITE_RUNS.problems(new)
        if problems:
            raise RuntimeError(f"re-test made an invalid row: {'; '.join(problems)}")
        con = connect(db, [SUITE_RUNS])
        try:
            written += SUITE_RUNS.insert(con, new)
        finally:
            con.close()
        if progress:
            print(
                f"{target} {row['task']} {row['setup']} {row['split']} "
                f"r{row['repetition']}: {row['success'] / row['episodes']:.3f} -> "
                f"{new['success'] / new['episodes']:.3f}",
                flush=True,
            )
    return written
