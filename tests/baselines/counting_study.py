"""A study for the engine's own tests: tasks that log each execution and sleep.

Every task appends ``NAME RUNNER`` to ``executions.log`` in the database's
folder (the one the engine hands a plan) when it runs (one
short ``O_APPEND`` write: lines of concurrent writers do not mix), sleeps, and
returns one row; ``RUNNER`` is the ``COUNTING_RUNNER`` variable of the runner
that started it. No torch: a runner starts in a second. Run one with::

    python -c "from tests.baselines.counting_study import main; main()" DB OUT
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.engine import grid, results

TABLE = results.Table(
    "counted",
    (("preset", "TEXT"), ("name", "TEXT"), ("runner", "TEXT")),
    ("preset", "name"),
    required=("runner",),
)


@dataclass(frozen=True)
class Preset:
    """``tasks`` tasks of ``seconds`` each."""

    name: str = "count"
    tasks: int = 16
    seconds: float = 0.4
    seed: int = 0


def plan(preset: Preset, done: set[tuple[Any, ...]], folder: Path) -> list[grid.Task]:
    """One task per missing row."""
    return [
        grid.Task(
            preset=preset.name,
            policy=f"t{i:02d}",
            train="-",
            repetition=0,
            tests=(("-", "-"),),
            episodes=1,
            seed=i,
            overrides={
                "log": str(folder / "executions.log"),
                "seconds": preset.seconds,
            },
        )
        for i in range(preset.tasks)
        if (preset.name, f"t{i:02d}") not in done
    ]


def run_task(task: grid.Task) -> grid.Result:
    """Log the execution, sleep, return the row."""
    runner = os.environ.get("COUNTING_RUNNER", "?")
    fd = os.open(task.overrides["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    try:
        os.write(fd, f"{task.policy} {runner}\n".encode())
    finally:
        os.close(fd)
    time.sleep(task.overrides["seconds"])
    row = {"preset": task.preset, "name": task.policy, "runner": runner}
    return grid.Result(task=task, rows=[row])


STUDY = grid.Study(
    name="counting", table=TABLE, plan=plan, run_task=run_task, seed_tag="count"
)


def main() -> None:
    """Run the study once the file ``OUT/go`` exists (runners start together)."""
    import sys

    parser = argparse.ArgumentParser()
    parser.add_argument("db")
    parser.add_argument("out")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(sys.argv[1:])
    out = Path(args.out)
    while not (out / "go").exists():
        time.sleep(0.02)
    stats = grid.run(STUDY, Preset(), out, db=args.db, workers=args.workers)
    print(stats)
