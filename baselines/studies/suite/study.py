"""The task-suite study: a learner beside the floor family and the ceiling, per task.

For every (task, setup) cell of a preset and every repetition r:

* each of the preset's learners is trained on the task's training split at that
  setup (the task's world, local sensing, its own seed): ``ddqn``, Double DQN
  (:mod:`baselines.learners.ddqn`), and ``ppo``, PPO with one learner
  (:mod:`baselines.learners.ppo` as IPPO with a team of one: actor and critic read
  the learner's observation only; it acts by sampling its policy, as the MARL
  study's PPO learners do);
* it is tested for K episodes on the task's scoring split (``test``; the
  ad-hoc task also on ``train``, so its score among the held-out teammates
  sits beside its score among the training ones);
* every heuristic of the floor family applicable to the task
  (:data:`baselines.scoring.heuristics.HEURISTICS`: random, goal, follow,
  follow-goal, keeper) and the ceiling (:mod:`baselines.scoring.ceiling`: the
  scripted policy in the learner's seat) are tested on the *same* K seeded
  episodes of repetition r.

The first episode seed of a test depends on the preset's seed, the repetition,
the cell and the split only (:func:`baselines.engine.grid.eval_seed`), so repetition
r's learner and every comparison policy face the same scenes: the
repetition-level paired tests of :mod:`baselines.studies.suite.report` compare a
learner's repetition with the heuristics' on its own episodes.

Every run - one (task, setup, split, repetition, policy) - is one row of the
``suite_runs`` table; the learners are kept under ``checkpoints/`` beside the
database (``OUT/checkpoints`` by default; the row names its file relative to
the database's folder) so that anyone can re-evaluate them. Run a preset::

    python -m baselines run --preset suite --out results/suite --workers 2
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.common import Setup, derive_seed, training_config
from baselines.engine.checkpoints import learner_checkpoint, training_cells
from baselines.engine.grid import Result, Study, Task
from baselines.engine.results import (
    EVALUATION_COLUMNS,
    MEAN_COLUMNS,
    OUTCOME_COUNT_COLUMNS,
    TRAINING_COLUMNS,
    Table,
    env_version,
    evaluation_cells,
)
from baselines.learners import get_learner, is_learner
from baselines.learners.seat_batch import PROTOCOL, run_episodes
from baselines.scoring.batched import WORLDS
from baselines.scoring.ceiling import evaluate_ceiling
from baselines.scoring.evaluate import (
    SUMMARY_COLUMNS,
    Recorded,
    summarise,
    summary_cells,
)
from baselines.scoring.heuristics import make_heuristic
from baselines.scoring.outcomes import (
    OUTCOME_DEFAULTS,
    negative_columns,
    outcome_list_problems,
)
from baselines.studies.suite.presets import (
    CEILINGS,
    LEARNER,
    SuitePreset,
    splits,
)
from segswarm.tasks import get_task

NO_TRAINING = "-"


def _cell(task: str, setup: str) -> str:
    return f"{task}:{setup}"


def _uncell(name: str) -> tuple[str, str]:
    task, _, setup = name.partition(":")
    return task, setup


# -- the table ---------------------------------------------------------------------


def check_run(row: Mapping[str, Any]) -> list[str]:
    """Why a ``suite_runs`` row is inconsistent."""
    n = row["episodes"]
    if n < 1:
        return [f"episodes is {n}"]
    out = negative_columns(
        row,
        (
            "repetition",
            "mean_steps",
            "mean_segregated",
            "train_frames",
            "train_seconds",
            "eval_seconds",
        ),
    )
    if row["split"] not in ("train", "test"):
        out.append(f"split is {row['split']!r}")
    if is_learner(row["policy"]) and row.get("train_frames") is None:
        out.append("train_frames NULL")
    return out + outcome_list_problems(row, n)


SUITE_RUNS = Table(
    name="suite_runs",
    columns=(
        ("preset", "TEXT NOT NULL"),
        ("task", "TEXT NOT NULL"),
        ("setup", "TEXT NOT NULL"),
        ("split", "TEXT NOT NULL"),
        ("repetition", "INTEGER NOT NULL"),
        ("policy", "TEXT NOT NULL"),
        ("episodes", "INTEGER"),
        *OUTCOME_COUNT_COLUMNS,
        *MEAN_COLUMNS,
        ("explored_states", "INTEGER"),
        *TRAINING_COLUMNS,
        ("checkpoint", "TEXT"),  # the learner's file, relative to the database's folder
        *EVALUATION_COLUMNS,  # outcomes: a JSON list, every episode's outcome code
    ),
    key=("preset", "task", "setup", "split", "repetition", "policy"),
    required=(*SUMMARY_COLUMNS, "eval_seed", "outcomes"),
    check=check_run,
    defaults=OUTCOME_DEFAULTS,
)


# -- plan and task -------------------------------------------------------------------


def plan(preset: SuitePreset, done: set[tuple[Any, ...]], folder: Path) -> list[Task]:
    """The tasks whose rows are not all in ``done``, repetition by repetition.

    The learners are saved under ``folder / "checkpoints"`` (the database's
    folder: a row's ``checkpoint`` is relative to it).
    """
    tasks = []

    def missing(task: str, setup: str, rep: int, policy: str) -> tuple[Any, ...]:
        return tuple(
            (_cell(task, setup), split)
            for split in splits(task)
            if (preset.name, task, setup, split, rep, policy) not in done
        )

    for rep in range(preset.repetitions):
        for task, setup in preset.cells:
            for learner in preset.learners:
                tests = missing(task, setup, rep, learner)
                if not tests:
                    continue
                name = learner_file(preset.name, learner, task, setup, rep)
                overrides = {
                    **preset.overrides(learner),
                    "task": task,
                    "total_frames": preset.total_frames(task, learner),
                }
                # Double DQN keeps the seeds it had before PPO joined.
                tag = ("train",) if learner == LEARNER else ("train", learner)
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=learner,
                        train=_cell(task, setup),
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed(*tag, preset.seed, task, setup, rep),
                        overrides=overrides,
                        checkpoint=str(folder / "checkpoints" / name),
                    )
                )
        for task in preset.tasks:
            for policy in preset.policies(task):
                tests = tuple(
                    t
                    for setup in preset.setups(task)
                    for t in missing(task, setup, rep, policy)
                )
                if tests:
                    tasks.append(
                        Task(
                            preset=preset.name,
                            policy=policy,
                            train=_cell(task, NO_TRAINING),
                            repetition=rep,
                            tests=tests,
                            episodes=preset.episodes,
                            seed=derive_seed(
                                "heuristic", preset.seed, task, policy, rep
                            ),
                        )
                    )
    return tasks


def learner_file(preset: str, learner: str, task: str, setup: str, rep: int) -> str:
    """The file name of a preset's learner, under ``checkpoints/``."""
    return f"{preset}-{learner}-{task}-{setup}-r{rep}.pt"


def run_task(task: Task) -> Result:
    """Train (or load) the learner, or make the comparison policy; test it."""
    ckpt: dict[str, Any] | None = None
    extra: dict[str, Any] = {}
    name, _ = _uncell(task.train)
    suite_task = get_task(name)
    learner: Any = None
    sensing: str | None = None  # a learner's, or a heuristic's split's
    observation: str | None = None
    if is_learner(task.policy):
        _, setup = _uncell(task.train)
        algorithm = get_learner(task.policy, seats="one")
        cfg = algorithm.config(task.seed, setup, task.overrides)
        ckpt, for_driver = learner_checkpoint(
            task, lambda: algorithm.train(cfg), training_config(cfg)
        )
        # PPO's policy samples from its own generator, seeded by the run's seed:
        # its rows are reproducible like every other row.
        learner = algorithm.policy(ckpt, task.seed)
        sensing = ckpt["config"]["sensing"]
        observation = ckpt["config"]["observation"]
        extra = {
            "explored_states": ckpt.get("explored_states"),
            **training_cells(ckpt),
            # Named from the task, not task.checkpoint: a worker without the
            # driver's disk (Ray) gets the learner inside the task and no path,
            # and the driver saves it under this name.
            "checkpoint": str(
                Path("checkpoints")
                / learner_file(task.preset, task.policy, name, setup, task.repetition)
            ),
        }
        if not for_driver:
            ckpt = None  # already saved: nothing for the driver to write
    rows = []
    for (test, split), seed in zip(task.tests, task.seeds, strict=True):
        _, setup = _uncell(test)
        if learner is not None:
            policy = learner
        elif task.policy in CEILINGS:
            policy = task.policy
        else:  # a heuristic (its draws restarted per episode: seat_batch)
            cfg_env = suite_task.config(split, setup)
            policy = make_heuristic(
                task.policy,
                cfg_env.n_sectors,
                task.seed,
                action_set=cfg_env.action_set,
                observation=cfg_env.observation,
            )
            sensing, observation = cfg_env.sensing, cfg_env.observation
        rows.append(
            {
                "preset": task.preset,
                "task": name,
                "setup": setup,
                "split": split,
                "repetition": task.repetition,
                "policy": task.policy,
                **measure(
                    policy,
                    name,
                    split,
                    setup,
                    task.episodes,
                    seed,
                    sensing=sensing,
                    observation=observation,
                    run_seed=task.seed,
                ),
                **extra,
            }
        )
    return Result(task=task, rows=rows, checkpoint=ckpt)


def measure(
    policy: Any,
    task: str,
    split: str,
    setup: str,
    episodes: int,
    seed: int,
    sensing: str | None = None,
    observation: str | None = None,
    run_seed: int = 0,
    worlds: int = WORLDS,
) -> dict[str, Any]:
    """Test ``policy`` for ``episodes`` episodes of ``task``'s ``split`` at ``setup``.

    Evaluation protocol 2 (:mod:`baselines.learners.seat_batch`): episode i is
    reset with ``seed + i``, the episodes run ``worlds`` at a time, a policy's
    random draws are each episode's own (seeded from ``run_seed`` and the
    episode's seed). The ceilings, deterministic, run one episode after
    another (the same outcomes either way).

    Args:
        policy: A seat policy (a learner's, a heuristic), or the name of a ceiling
            (:data:`~baselines.studies.suite.presets.CEILINGS`: the scripted
            policy in the learner's seat).
        task: The task's name.
        split: The task's split (``"test"``, or the ad-hoc task's ``"train"``).
        setup: The setup, e.g. ``"10x3"``.
        episodes: How many episodes.
        seed: The first episode's seed.
        sensing: The sensing the policy reads (a learner: what it was
            trained on); None for a ceiling.
        observation: The observation layout, likewise.
        run_seed: The row's run seed (its policy's draws start from it).
        worlds: Batched worlds at most.

    Returns:
        A suite row's summary and evaluation cells.
    """
    env = get_task(task).env_fields(split, setup)
    size = Setup.parse(setup)
    t0 = time.perf_counter()
    records: Sequence[Recorded]
    if isinstance(policy, str):
        if policy not in CEILINGS:
            raise ValueError(
                f"policy must be a policy object or one of {CEILINGS}: {policy!r}"
            )
        records = evaluate_ceiling(
            size, episodes, seed=seed, discrete=policy == "ceiling_discrete", **env
        )
    else:
        fields = {**size.env_fields(), **env}
        fields.update(sensing=sensing, observation=observation)
        records = run_episodes(policy, fields, episodes, seed, run_seed, worlds)
    outcomes = [r.outcome for r in records]
    return {
        **summary_cells(summarise(records)),
        **evaluation_cells(t0, seed, outcomes, env_version(), PROTOCOL),
    }


STUDY = Study(
    name="suite",
    table=SUITE_RUNS,
    plan=plan,
    run_task=run_task,
    seed_tag="suite-eval",
)
