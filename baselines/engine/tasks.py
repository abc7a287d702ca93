"""What a study hands the engine: its tasks, their results, the study itself.

A :class:`Study` is a results table, a ``plan`` listing the :class:`Task`
objects whose rows are missing, and a task function returning a
:class:`Result`; :func:`eval_seed` gives every policy of a repetition the same
test episodes. Re-exported by :mod:`baselines.engine.grid`, which runs them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from baselines.common import derive_seed
from baselines.engine.results import Table


@dataclass(frozen=True)
class Task:
    """One unit of work: train (or load) a policy and run its tests.

    Attributes:
        preset: Preset name.
        policy: What is tested (a learner's algorithm or a heuristic).
        train: What it trains on (the study's name for it; ``"-"``: nothing).
        repetition: Repetition index.
        tests: (test, condition) pairs still missing from the table.
        episodes: Episodes per test.
        seed: Training / policy seed.
        overrides: Config overrides of the trained algorithm.
        checkpoint: Where the learner is saved (and loaded from if it exists);
            ``None`` on workers that do not share the driver's disk.
        preloaded: The saved learner itself, shipped to such workers.
        seeds: First episode seed of each test, filled in by :func:`run`.
        on_mismatch: A saved learner that does not match: ``"retrain"`` it or
            ``"refuse"`` (raise); set by :func:`run`.
    """

    preset: str
    policy: str
    train: str
    repetition: int
    tests: tuple[tuple[str, str], ...]
    episodes: int
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)
    checkpoint: str | None = None
    preloaded: dict[str, Any] | None = None
    seeds: tuple[int, ...] = ()
    on_mismatch: str = "retrain"

    @property
    def ident(self) -> tuple[str, str, int]:
        """(policy, train, repetition): unique within a plan."""
        return (self.policy, self.train, self.repetition)


@dataclass
class Result:
    """What a task sends back: its rows and, if the driver must save it, a learner."""

    task: Task
    rows: list[dict[str, Any]]
    checkpoint: dict[str, Any] | None = None


class Preset(Protocol):
    """What the engine reads of a study's preset."""

    @property
    def name(self) -> str:
        """The preset's name (in every row's key)."""
        ...

    @property
    def seed(self) -> int:
        """Base seed of the whole grid."""
        ...


@dataclass(frozen=True)
class Study:
    """An experiment the engine can run on any of its presets.

    Attributes:
        name: Short name, for messages.
        table: The table its rows go to.
        plan: ``plan(preset, done_keys, folder) -> [Task]``: the tasks whose
            rows are not all in ``done_keys``, in the order to run them; a
            learner's checkpoint goes under ``folder / "checkpoints"``, and
            ``folder`` is the database's (the rows name their learners'
            files relative to it).
        run_task: ``run_task(task) -> Result``; a module-level function (it is
            pickled to pool and Ray workers).
        seed_tag: Salt of the study's evaluation seeds.
        also_creates: Other tables its databases carry.
    """

    name: str
    table: Table
    plan: Callable[[Any, set[tuple[Any, ...]], Path], list[Task]]
    run_task: Callable[[Task], Result]
    seed_tag: str
    also_creates: tuple[Table, ...] = ()

    @property
    def tables(self) -> tuple[Table, ...]:
        """Every table the study's databases carry."""
        return (*self.also_creates, self.table)


def eval_seed(tag: str, seed: int, repetition: int, test: str, condition: str) -> int:
    """The first episode seed of a test: shared by every policy (common numbers)."""
    return derive_seed(tag, seed, repetition, test, condition) % 1_000_000_000
