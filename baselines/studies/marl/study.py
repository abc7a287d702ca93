"""The multi-agent study: k learners per team, five algorithms, ad-hoc tests.

For every training team of a preset (``5x2/k2/one-per-group``: two groups of five,
one learner in each) and every repetition, each algorithm (IQL, VDN, QMIX, MAPPO,
IPPO) trains a team, which is then tested for K episodes

* on its own team among the teammates it trained with (FL-ORCA, segswarm
  variant), and among *other* teammates - FL-ORCA with the paper's rules as
  written (``variant="paper"``) and goal-seeking ORCA - (the ad-hoc test);
* on the preset's composition tests (e.g. one learner alone among scripted
  robots, or larger groups) among its training teammates.

On every test the same seeded episodes are given to the comparison policies:
the single-learner Double DQN (trained among scripted robots on the team's
setup, deployed to every seat), the ``follow`` and ``random`` heuristics in every
seat, and the purely scripted swarm (the seats' robots left to FL-ORCA and
scored by the same rules).

Results go to the ``marl_runs`` table, one row per (policy, training team,
repetition, test team, teammates); :mod:`baselines.engine.grid` runs, resumes and
seeds the tasks (in this process, on a process pool or on Ray), and
:mod:`baselines.studies.marl.report` makes the tables and figures::

    python -m baselines run --preset marl --out results/marl --workers 2
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from baselines.common import Setup, derive_seed, training_config, world_config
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
from baselines.scoring.outcomes import (
    OUTCOME_COLUMNS,
    OUTCOME_DEFAULTS,
    negative_columns,
    outcome_row_problems,
    parse_outcomes,
)
from baselines.scoring.team_evaluate import (
    TeamPolicy,
    evaluate_scripted,
    evaluate_team,
    per_learner,
    summarise_team,
)
from baselines.studies.marl.presets import TEAMMATES, MARLPreset
from baselines.studies.tables import RUNS
from baselines.teams import Team
from segswarm.sim.outcomes import Outcome

NO_TRAINING = "-"


# -- the table ---------------------------------------------------------------------


def check_marl_run(row: Mapping[str, Any]) -> list[str]:
    """Why a ``marl_runs`` row is inconsistent (its columns are there, typed)."""
    n, total = row["episodes"], row["learner_episodes"]
    if n < 1 or total < 1:
        return [f"episodes {n}, learner_episodes {total}: need at least 1"]
    out = negative_columns(
        row,
        (
            "repetition",
            "mean_steps",
            "mean_segregated",
            "mean_contacts",
            "train_frames",
            "train_seconds",
            "train_fps",
            "eval_seconds",
        ),
    )
    for name in ("team_success", "mean_segregated"):
        if not 0 <= row[name] <= 1 + 1e-9:
            out.append(f"{name} {row[name]} is not in [0, 1]")
    if row.get("mean_return") is None and row["policy"] != "scripted":
        out.append("mean_return NULL")
    if is_learner(row["policy"]) and row.get("train_frames") is None:
        out.append("train_frames NULL")
    try:
        episodes = parse_outcomes(row["outcomes"])
    except ValueError as err:
        return [*out, str(err)]
    if not (
        isinstance(episodes, list)
        and len(episodes) == n
        and all(isinstance(e, list) and e for e in episodes)
    ):
        return [*out, f"outcomes is not a list of {n} non-empty lists"]
    codes = [c for e in episodes for c in e]
    out += outcome_row_problems(row, total, codes)
    if not out:
        won = sum(all(c == Outcome.SUCCESS for c in e) for e in episodes) / n
        if abs(won - row["team_success"]) > 1e-9:
            out.append(f"team_success {row['team_success']} but outcomes say {won}")
    return out


MARL_RUNS = Table(
    name="marl_runs",
    columns=(
        ("preset", "TEXT"),
        ("policy", "TEXT"),
        ("train_team", "TEXT"),
        ("repetition", "INTEGER"),
        ("test_team", "TEXT"),
        ("teammates", "TEXT"),
        ("episodes", "INTEGER"),
        ("learner_episodes", "INTEGER"),
        *OUTCOME_COUNT_COLUMNS,
        ("team_success", "REAL"),
        *MEAN_COLUMNS,
        ("mean_contacts", "REAL"),
        *TRAINING_COLUMNS,
        *EVALUATION_COLUMNS,  # outcomes: JSON, per episode every learner's code
    ),
    key=("preset", "policy", "train_team", "repetition", "test_team", "teammates"),
    required=(
        "episodes",
        "learner_episodes",
        *OUTCOME_COLUMNS,
        "team_success",
        "mean_steps",
        "mean_segregated",
        "mean_contacts",
        "eval_seed",
        "outcomes",
    ),
    check=check_marl_run,
    defaults=OUTCOME_DEFAULTS,
)


# -- plan and task -------------------------------------------------------------------


def plan(preset: MARLPreset, done: set[tuple[Any, ...]], folder: Path) -> list[Task]:
    """Missing tasks, repetition by repetition (rep 0 of everything first)."""
    tasks = []

    def missing(
        policy: str, train: str, rep: int, tests: Iterable[tuple[str, str]]
    ) -> tuple[tuple[str, str], ...]:
        return tuple(
            (t, c)
            for t, c in tests
            if (preset.name, policy, train, rep, t, c) not in done
        )

    # The preset's task reaches every learner's config and every test's env.
    world = {"task": preset.task} if preset.task else {}
    for rep in range(preset.repetitions):
        for team in preset.teams:
            for algo in preset.algos:
                tests = missing(algo, team, rep, preset.tests_for(team))
                if tests:
                    slug = team.replace("/", "_")
                    tasks.append(
                        Task(
                            preset=preset.name,
                            policy=algo,
                            train=team,
                            repetition=rep,
                            tests=tests,
                            episodes=preset.episodes,
                            seed=derive_seed(
                                "marl-train", preset.seed, algo, team, rep
                            ),
                            overrides={**preset.overrides(algo), **world},
                            checkpoint=str(
                                folder
                                / "checkpoints"
                                / f"{preset.name}-{algo}-{slug}-r{rep}.pt"
                            ),
                        )
                    )
        all_tests = preset.all_tests()
        for single in preset.learner_comparisons():
            by_setup: dict[Setup, list[tuple[str, str]]] = defaultdict(list)
            for t, c in all_tests:
                by_setup[preset.single_setup_for(t)].append((t, c))
            for setup, tests_ in by_setup.items():
                train = f"{setup.name}/k1/random"
                tests = missing(single, train, rep, tests_)
                if tests:
                    tasks.append(
                        Task(
                            preset=preset.name,
                            policy=single,
                            train=train,
                            repetition=rep,
                            tests=tests,
                            episodes=preset.episodes,
                            seed=derive_seed(
                                "marl-train", preset.seed, single, train, rep
                            ),
                            overrides={**preset.overrides(single), **world},
                            checkpoint=str(
                                folder
                                / "checkpoints"
                                / f"{preset.name}-{single}-{setup.name}-r{rep}.pt"
                            ),
                        )
                    )
        for name in preset.comparisons:
            if is_learner(name):
                continue
            tests = missing(name, NO_TRAINING, rep, all_tests)
            if tests:
                tasks.append(
                    Task(
                        preset=preset.name,
                        policy=name,
                        train=NO_TRAINING,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("marl-heuristic", preset.seed, name, rep),
                        overrides=dict(world),
                    )
                )
    return tasks


def _config(task: Task) -> Any:
    """The algorithm config of a task's learner (a team, or one seat's setup)."""
    learner = get_learner(task.policy)
    team = Team.parse(task.train)
    where = task.train if learner.seats == "team" else team.setup.name
    return learner.config(task.seed, where, {**task.overrides, "tensorboard": False})


def _test_fields(task: Task, mates: str) -> dict[str, Any]:
    """The env fields of a test among teammates ``mates``: the task's world."""
    world = {"task": task.overrides["task"]} if task.overrides.get("task") else {}
    return {**world, **TEAMMATES[mates]}


def _policy(
    task: Task, ckpt: dict[str, Any] | None, seed: int, fields: dict[str, Any]
) -> TeamPolicy | None:
    """The team policy of a test in the world of ``fields`` (``None``: scripted)."""
    if task.policy == "scripted":
        return None
    if task.policy in ("random", "follow"):
        from baselines.scoring.heuristics import make_heuristic

        cfg = world_config(fields)
        return per_learner(
            make_heuristic(
                task.policy,
                cfg.n_sectors,
                seed,
                action_set=cfg.action_set,
                observation=cfg.observation,
            )
        )
    assert ckpt is not None
    learner = get_learner(task.policy)
    if learner.seats == "one":  # deployed to every seat
        return per_learner(learner.policy(ckpt, seed))
    policy: TeamPolicy = learner.policy(ckpt, seed)
    return policy


def run_task(task: Task) -> Result:
    """Train (or load) one policy, or make a comparison policy; run its tests."""
    ckpt: dict[str, Any] | None = None
    for_driver = False
    extra: dict[str, Any] = {}
    if is_learner(task.policy):
        cfg = _config(task)
        ckpt, for_driver = learner_checkpoint(
            task, lambda: get_learner(task.policy).train(cfg), training_config(cfg)
        )
        extra = training_cells(ckpt)
    rows = []
    version = env_version()
    for (test, mates), seed in zip(task.tests, task.seeds, strict=True):
        t0 = time.perf_counter()
        team = Team.parse(test)
        fields = _test_fields(task, mates)
        if ckpt is not None:  # test under the sensing and observation it trained on
            fields.update(
                sensing=ckpt["config"]["sensing"],
                observation=ckpt["config"]["observation"],
            )
        policy = _policy(task, ckpt, derive_seed("act", task.seed, test, mates), fields)
        if policy is None:
            records = evaluate_scripted(team, task.episodes, seed=seed, **fields)
        else:
            records = evaluate_team(policy, team, task.episodes, seed=seed, **fields)
        s = summarise_team(records)
        rows.append(
            {
                "preset": task.preset,
                "policy": task.policy,
                "train_team": task.train,
                "repetition": task.repetition,
                "test_team": test,
                "teammates": mates,
                "episodes": s["episodes"],
                "learner_episodes": s["learner_episodes"],
                **{k: s[k] for k in OUTCOME_COLUMNS},
                "team_success": s["team_success"],
                "mean_steps": s["mean_steps"],
                "mean_return": s["mean_return"] if policy is not None else None,
                "mean_segregated": s["mean_segregated"],
                "mean_contacts": s["mean_contacts"],
                **evaluation_cells(
                    t0, seed, [list(r.outcomes) for r in records], version
                ),
                **extra,
            }
        )
    return Result(task=task, rows=rows, checkpoint=ckpt if for_driver else None)


STUDY = Study(
    name="marl",
    table=MARL_RUNS,
    plan=plan,
    run_task=run_task,
    seed_tag="marl-eval",
    # The MARL databases have always carried the single-learner table too
    # (empty): one file can hold both studies, and stored files stay alike.
    also_creates=(RUNS,),
)
