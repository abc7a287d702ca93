"""The paper's single-learner study: Fixed and Extrapolation, on the experiment grid.

For every training setup S of a preset and every repetition, one learner (the
paper's Double DQN unless the preset names another registered one) is trained
on S (local sensing, as in the paper), then tested for K episodes on S
(*Fixed*) and on every larger setup T of the preset (*Extrapolation*: at least
as many robots per group and groups), under each sensing mode of the preset.
The heuristics (:mod:`baselines.scoring.heuristics`) are tested on the same
episodes (the same seeds) of every test setup, so they sit in the same tables.

Every run - one (train setup, repetition, test setup, sensing, policy) - is one
row of the ``runs`` table (:mod:`baselines.studies.tables`);
:mod:`baselines.engine.grid` runs the tasks, resumes and seeds them, and
:mod:`baselines.studies.paper.report` makes the tables and figures. Run a preset
end to end with the experiment command line::

    python -m baselines run --preset quick --out results/quick
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.common import (
    Setup,
    derive_seed,
    resolve_observation,
    training_config,
    world_config,
    world_fields,
)
from baselines.engine.checkpoints import learner_checkpoint, training_cells
from baselines.engine.grid import Result, Study, Task
from baselines.engine.results import (
    env_version,
    evaluation_cells,
)
from baselines.learners import get_learner, is_learner
from baselines.learners.seat_batch import PROTOCOL, run_episodes
from baselines.scoring.evaluate import (
    summarise,
    summary_cells,
)
from baselines.scoring.heuristics import make_heuristic
from baselines.studies.tables import RUNS

#: The paper's learner, Double DQN: every paper preset's default.
LEARNER = "ddqn"
NO_TRAINING = "-"  # train_setup of the heuristics' rows


# -- presets ---------------------------------------------------------------------


def _grid(robots: Iterable[int], groups: Iterable[int]) -> tuple[Setup, ...]:
    return tuple(Setup(r, g) for r in robots for g in groups)


@dataclass(frozen=True)
class Preset:
    """A grid of experiments.

    Attributes:
        name: Preset name (part of every row's key).
        train_setups: Setups a learner is trained on.
        test_setups: Setups tested; each learner is tested on those at least as
            large as its training setup.
        repetitions: Independent trainings per setup (the paper: 30).
        episodes: Test episodes per run (the paper: 100).
        sensings: Sensing modes the learners are tested under.
        heuristic_sensings: Sensing modes the heuristics are tested under.
        heuristics: Heuristic policies in the tables.
        learner: The learner (a registered one-seat learner; the paper's is
            Double DQN, ``ddqn``).
        settings: The learner's config overrides, under its registry entry's
            ``settings`` key (``ddqn``: :class:`~baselines.learners.ddqn.DDQNConfig`
            fields).
        seed: Base seed of the whole grid.
        task: The world, a task of :mod:`segswarm.tasks` ('': the default);
            learners train in it and every policy is tested in it.
        env: More env config fields of the world, over the task's.
    """

    name: str
    train_setups: tuple[Setup, ...]
    test_setups: tuple[Setup, ...]
    repetitions: int
    episodes: int
    sensings: tuple[str, ...] = ("local", "global")
    heuristic_sensings: tuple[str, ...] = ("local",)
    heuristics: tuple[str, ...] = ("random", "goal", "follow")
    learner: str = LEARNER
    settings: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    seed: int = 0
    task: str = ""
    env: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Validate the learner's name early."""
        get_learner(self.learner, seats="one")

    def overrides(self) -> dict[str, Any]:
        """The learner's config overrides (its entry's ``settings`` key)."""
        return dict(self.settings.get(get_learner(self.learner).settings, {}))

    def world(self) -> dict[str, Any]:
        """The world's config fields (``task``, ``env``); empty by default."""
        out: dict[str, Any] = {"task": self.task} if self.task else {}
        if self.env:
            out["env"] = dict(self.env)
        return out

    def tests_for(self, train: Setup) -> list[Setup]:
        """The test setups of a learner trained on ``train`` (Fixed first)."""
        larger = [t for t in self.test_setups if t.is_larger_or_equal(train)]
        return sorted(larger, key=lambda t: (t != train, t.groups, t.robots))


PRESETS: dict[str, Preset] = {
    "tiny": Preset(  # for tests: seconds, not minutes
        name="tiny",
        train_setups=(Setup(5, 1),),
        test_setups=(Setup(5, 1), Setup(5, 2)),
        repetitions=2,
        episodes=2,
        sensings=("local",),
        heuristics=("random", "goal"),
        settings={
            "ddqn": {
                "total_frames": 300,
                "worlds": 10,  # whole batches of 50 frames: exactly 300
                "init_random_frames": 100,
                "frames_per_batch": 50,
                "updates_per_frame": 0.04,
                "batch_size": 32,
                "eval_episodes": 0,
            }
        },
    ),
    "quick": Preset(  # <= 15 minutes on 2 cores, one worker
        name="quick",
        train_setups=(Setup(5, 1), Setup(5, 2)),
        test_setups=(*_grid((5, 10), (1, 2)), Setup(5, 3)),
        repetitions=3,
        episodes=50,
        settings={
            "ddqn": {"total_frames": 30_000, "eval_every": 30_000, "eval_episodes": 0}
        },
    ),
    "paper-small": Preset(  # <= 2 hours on 2 cores, one worker
        name="paper-small",
        train_setups=_grid((5, 10), (1, 2, 3)),
        test_setups=_grid((5, 10, 15, 20), (1, 2, 3, 4)),
        repetitions=3,
        episodes=50,
        settings={
            "ddqn": {"total_frames": 40_000, "eval_every": 40_000, "eval_episodes": 0}
        },
    ),
    "paper": Preset(  # the full protocol, for a cluster
        name="paper",
        train_setups=_grid((5, 10, 15, 20, 25), (1, 2, 3, 4, 8)),
        test_setups=_grid((5, 10, 15, 20, 25), (1, 2, 3, 4, 8)),
        repetitions=30,
        episodes=100,
        heuristic_sensings=("local", "global"),
        settings={"ddqn": {"total_frames": 200_000, "eval_every": 50_000}},
    ),
}


def learner_of(keys: Iterable[tuple[str, ...]]) -> str:
    """The trained policy of a preset's cells or rows (their key's last field).

    A paper preset trains one learner; :data:`LEARNER` where none is there yet.
    """
    return next((k[-1] for k in keys if k[0] != NO_TRAINING), LEARNER)


# -- plan and task -------------------------------------------------------------------


def plan(preset: Preset, done: set[tuple[Any, ...]], folder: Path) -> list[Task]:
    """The tasks whose rows are not all in ``done``, repetition by repetition.

    Repetition 0 of every setup and policy comes first, so a partial run (a time
    limit, ``--max-tasks``) covers the whole grid once before it repeats.
    """
    tasks = []
    for rep in range(preset.repetitions):
        for train in preset.train_setups:
            tests = tuple(
                (t.name, s)
                for t in preset.tests_for(train)
                for s in preset.sensings
                if (preset.name, train.name, rep, t.name, s, preset.learner) not in done
            )
            if tests:
                name = f"{preset.name}-{preset.learner}-{train.name}-r{rep}.pt"
                ckpt = folder / "checkpoints" / name
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=preset.learner,
                        train=train.name,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("train", preset.seed, train.name, rep),
                        overrides={**preset.overrides(), **preset.world()},
                        checkpoint=str(ckpt),
                    )
                )
        for name in preset.heuristics:
            tests = tuple(
                (t.name, s)
                for t in preset.test_setups
                for s in preset.heuristic_sensings
                if (preset.name, NO_TRAINING, rep, t.name, s, name) not in done
            )
            if tests:
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=name,
                        train=NO_TRAINING,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("heuristic", preset.seed, name, rep),
                        overrides=preset.world(),
                    )
                )
    return tasks


def run_task(task: Task) -> Result:
    """Train (or load) the learner, or make the heuristic; test it on every test."""
    ckpt: dict[str, Any] | None = None
    extra: dict[str, Any] = {}
    if is_learner(task.policy):
        learner = get_learner(task.policy, seats="one")
        cfg = learner.config(task.seed, task.train, task.overrides)
        ckpt, for_driver = learner_checkpoint(
            task, lambda: learner.train(cfg), training_config(cfg)
        )
        policy: Any = learner.policy(ckpt, task.seed)
        observation = ckpt["config"]["observation"]
        world = world_fields(
            ckpt["config"].get("task", ""), ckpt["config"].get("env", {})
        )
        extra = {
            "explored_states": ckpt.get("explored_states"),
            **training_cells(ckpt),
        }
        if not for_driver:
            ckpt = None  # already saved: nothing for the driver to write
    else:
        # The heuristics read the observation the learners train on: the
        # preset's, else its task's ("paper" in the default world).
        observation = resolve_observation(
            task.overrides.get("task", ""),
            task.overrides.get("env", {}),
            task.overrides.get("observation", ""),
        )
        world = world_fields(
            task.overrides.get("task", ""),
            task.overrides.get("env", {}),
            observation=observation,
        )
        cfg = world_config(world)
        policy = make_heuristic(
            task.policy,
            cfg.n_sectors,
            task.seed,
            action_set=cfg.action_set,
            observation=observation,
        )
    rows = []
    version = env_version()
    for (test, sensing), seed in zip(task.tests, task.seeds, strict=True):
        t0 = time.perf_counter()
        fields = {**Setup.parse(test).env_fields(), **world}
        fields.update(sensing=sensing, observation=observation)
        # protocol 2: batched worlds, each episode's random draws its own
        records = run_episodes(policy, fields, task.episodes, seed, task.seed)
        s = summarise(records)
        rows.append(
            {
                "preset": task.preset,
                "train_setup": task.train,
                "repetition": task.repetition,
                "test_setup": test,
                "sensing": sensing,
                "policy": task.policy,
                **summary_cells(s),
                **evaluation_cells(
                    t0, seed, [r.outcome for r in records], version, PROTOCOL
                ),
                **extra,
            }
        )
    return Result(task=task, rows=rows, checkpoint=ckpt)


STUDY = Study(
    name="paper",
    table=RUNS,
    plan=plan,
    run_task=run_task,
    seed_tag="eval",
)
