"""A study for the disk-fault tests: tasks that save a learner and write big rows.

Each task "trains" a learner of ``learner_kb`` kilobytes (zeros), saved as
the real studies save theirs (:func:`baselines.engine.checkpoints.learner_checkpoint`,
in the task's process), and returns ``rows`` rows whose ``blob`` holds
``row_kb`` kilobytes of text: sizes the tests pick to fill a small disk at a
known step. No training, no env: a task takes milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.engine import checkpoints, grid, results

TABLE = results.Table(
    "stored",
    (
        ("preset", "TEXT NOT NULL"),
        ("name", "TEXT NOT NULL"),
        ("part", "INTEGER NOT NULL"),
        ("blob", "TEXT"),
    ),
    ("preset", "name", "part"),
    required=("blob",),
)


@dataclass(frozen=True)
class Preset:
    """``tasks`` tasks, each a learner of ``learner_kb`` and ``rows`` rows."""

    name: str = "disk"
    tasks: int = 6
    rows: int = 2
    learner_kb: int = 0
    row_kb: int = 1
    seed: int = 0


def plan(preset: Preset, done: set[tuple[Any, ...]], folder: Path) -> list[grid.Task]:
    """One task per name with a row missing; its learner under ``folder``."""
    return [
        grid.Task(
            preset=preset.name,
            policy=f"t{i}",
            train="-",
            repetition=0,
            tests=tuple(("-", str(part)) for part in range(preset.rows)),
            episodes=1,
            seed=i,
            overrides={"learner_kb": preset.learner_kb, "row_kb": preset.row_kb},
            checkpoint=(
                str(folder / "checkpoints" / f"t{i}.pt") if preset.learner_kb else None
            ),
        )
        for i in range(preset.tasks)
        if any((preset.name, f"t{i}", part) not in done for part in range(preset.rows))
    ]


def run_task(task: grid.Task) -> grid.Result:
    """Save the learner (if any), return the rows."""
    kb = task.overrides["learner_kb"]
    if kb:
        import torch

        weights = torch.zeros(kb * 256)  # 4-byte floats

        checkpoints.learner_checkpoint(
            task, lambda: {"format": "segswarm-disk-test-v1", "weights": weights}, {}
        )
    blob = f"{task.policy} " * (task.overrides["row_kb"] * 1024 // 3)
    rows = [
        {"preset": task.preset, "name": task.policy, "part": int(c), "blob": blob}
        for _, c in task.tests
    ]
    return grid.Result(task=task, rows=rows)


STUDY = grid.Study(
    name="disk", table=TABLE, plan=plan, run_task=run_task, seed_tag="disk"
)
