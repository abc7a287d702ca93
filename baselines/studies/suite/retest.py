"""Re-test kept learners: a preset's learners tested again, acting another way.

The suite keeps every learner it trains (each learner row names its
checkpoint). :func:`retest` loads the learners of a preset's rows that
``mode`` applies to (:data:`RETESTED`) and tests each again on the row's own
episodes - the same first seed, episode count, task, setup and split -
choosing its actions by ``mode``:

- ``"sample"`` (PPO): as the study tests PPO, sampling its categorical policy,
  each episode's draws from a generator seeded by its training seed and the
  episode (evaluation protocol 2, :mod:`baselines.learners.seat_batch`: this
  reproduces the rows the study writes exactly; tested);
- ``"greedy"`` (PPO): the policy's most probable action;
- ``"epsilon"`` (Double DQN, which the study tests greedily): a uniformly
  random action with probability ``eps_end``, the exploration rate its
  training ended at (0.05 in every suite preset, as DQN's Atari evaluation),
  else the greedy one; the draws are each episode's, as for ``"sample"``.

Re-tests are written under protocol 2: a ``"sample"`` re-test of a row stored
under protocol 1 (one generator running on from episode to episode) draws
other actions from the same policy.

Only valid rows are re-tested or copied. The new rows go into the same table
under the preset ``<preset>@<mode>``, with the original row's training
columns and checkpoint. Every other row of those
tasks (the other learner, the floor family, the ceilings: policies that do
not change) is copied there as it is, so ``<preset>@<mode>`` is a whole preset:
``python -m baselines report --preset <preset>@<mode>`` writes its pages
(the re-tested learner acting by ``mode`` against the floor on the same episodes), and
``python -m baselines ablation --base <preset> --variant <preset>@<mode>``
compares the two ways of acting, repetition by repetition. Rows already there
are kept (the command resumes). Command::

    python -m baselines retest --db DB --preset suite --mode greedy
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.engine.results import connect, read_rows, split_rows, transaction
from baselines.learners import get_learner
from baselines.learners.nets import load_checkpoint
from baselines.studies.suite.presets import splits
from baselines.studies.suite.study import SUITE_RUNS, measure

#: Each mode, and the learner whose rows it re-tests.
RETESTED = {"greedy": "ppo", "sample": "ppo", "epsilon": "ddqn"}
MODES = tuple(RETESTED)
#: Between a preset's name and the mode in a re-test's preset name.
RETEST_MARK = "@"


def retested_preset(preset: str, mode: str) -> str:
    """The preset name of ``preset``'s learners re-tested with ``mode``."""
    return f"{preset}{RETEST_MARK}{mode}"


def retest_rows(
    rows: Sequence[dict[str, Any]], mode: str, folder: Path
) -> list[dict[str, Any]]:
    """One learner's rows (its splits) tested again with ``mode``.

    As in the study, one policy object tests the splits one after the other in
    :func:`~baselines.studies.suite.presets.splits` order, so a sampling policy's
    generator runs on from one split's episodes into the next's.
    """
    order = {split: i for i, split in enumerate(splits(rows[0]["task"]))}
    rows = sorted(rows, key=lambda r: order[r["split"]])
    ckpt = load_checkpoint(folder / rows[0]["checkpoint"])
    policy = _acting(ckpt, mode)
    out = []
    for row in rows:
        cells = measure(
            policy,
            row["task"],
            row["split"],
            row["setup"],
            row["episodes"],
            row["eval_seed"],
            sensing=ckpt["config"]["sensing"],
            observation=ckpt["config"]["observation"],
            run_seed=int(ckpt["config"]["seed"]),
        )
        out.append({**row, "preset": retested_preset(row["preset"], mode), **cells})
    return out


def _acting(ckpt: dict[str, Any], mode: str) -> Any:
    """The checkpoint's learner acting by ``mode``, seeded by its training seed."""
    seed = int(ckpt["config"]["seed"])
    return get_learner(RETESTED[mode]).acting(ckpt, mode, seed)


def retested_of(preset: str) -> str:
    """The learner whose rows a preset name's re-test changed ("ppo", "ddqn")."""
    mode = preset.rpartition(RETEST_MARK)[2]
    if RETEST_MARK not in preset or mode not in RETESTED:
        raise ValueError(f"{preset!r} is not a re-test's preset (<preset>@<mode>)")
    return RETESTED[mode]


def retest(
    db: str | Path,
    preset: str,
    mode: str,
    tasks: Sequence[str] = (),
    folder: str | Path | None = None,
    progress: bool = True,
) -> int:
    """Re-test ``preset``'s rows of ``mode``'s learner (of ``tasks``, or all).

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
    learner = RETESTED[mode]
    mine, _ = split_rows(SUITE_RUNS, read_rows(db, SUITE_RUNS, preset))
    mine = [r for r in mine if not tasks or r["task"] in tasks]  # valid rows only
    learners: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in mine:
        if r["policy"] == learner:
            learners.setdefault((r["task"], r["setup"], r["repetition"]), []).append(r)
    if not learners:
        raise ValueError(
            f"no valid {learner} rows of preset {preset!r} in {db} (mode {mode!r} "
            f"re-tests {learner})"
        )
    base = Path(folder) if folder is not None else Path(db).parent
    target = retested_preset(preset, mode)
    written = 0
    con = connect(db, [SUITE_RUNS])
    try:
        # An invalid row of the target is replaced, a valid one is kept.
        invalid = frozenset(rowid for rowid, _, _ in SUITE_RUNS.scan(con, target))
        done = {k[1:] for k in SUITE_RUNS.done_keys(con, target, invalid)}
        with transaction(con):  # the unchanged policies' rows, as they are
            for row in mine:
                if row["policy"] != learner:
                    written += SUITE_RUNS.insert_over(
                        con, {**row, "preset": target}, invalid
                    )
        for key in sorted(learners):
            rows = learners[key]
            if all(SUITE_RUNS.key_of(r)[1:] in done for r in rows):
                continue
            new = retest_rows(rows, mode, base)
            for r in new:
                problems = SUITE_RUNS.problems(r)
                if problems:
                    raise RuntimeError(
                        f"re-test made an invalid row: {'; '.join(problems)}"
                    )
            with transaction(con):  # a learner's splits together
                for r in new:
                    written += SUITE_RUNS.insert_over(con, r, invalid)
            if progress:
                for old, r in zip(rows, new, strict=True):
                    print(
                        f"{target} {old['task']} {old['setup']} {old['split']} "
                        f"r{old['repetition']}: "
                        f"{old['success'] / old['episodes']:.3f} -> "
                        f"{r['success'] / r['episodes']:.3f}",
                        flush=True,
                    )
    finally:
        con.close()
    return written
