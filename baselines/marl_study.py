"""The multi-agent study: k learners per team, five algorithms, ad-hoc tests.

For every training team of a preset (``5x2/k2/one-per-group``: two groups of five,
one learner in each) and every repetition, each algorithm (IQL, VDN, QMIX, MAPPO,
IPPO) trains a team, which is then tested for K episodes

* on its own team among the teammates it trained with (FL-ORCA, segswarm
  variant), and among *other* teammates - FL-ORCA as SPEC §4 writes it
  (``variant="paper"``) and goal-seeking ORCA - (the ad-hoc test);
* on the preset's composition tests (e.g. one learner alone among scripted
  robots, or larger groups) among its training teammates.

On every test the same seeded episodes are given to the comparison policies:
the single-learner Double DQN (trained among scripted robots on the team's
setup, deployed to every seat), the ``follow`` and ``random`` heuristics in every
seat, and the purely scripted swarm (the seats' robots left to FL-ORCA and
scored by the same rules).

Results go to the ``marl_runs`` table of the experiment runner's SQLite database,
one row per (policy, training team, repetition, test team, teammates), in its own
transaction: a killed run resumes where it stopped, with the same process pool
and Ray options as :mod:`baselines.runner`::

    python -m baselines.runner --preset marl --out results/marl --workers 2
"""

from __future__ import annotations

import dataclasses
import functools
import json
import sqlite3
import sys
import time
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import Setup, atomic_write, derive_seed
from baselines.marl_common import (
    Team,
    TeamPolicy,
    evaluate_scripted,
    evaluate_team,
    per_learner,
    summarise_team,
)

VALUE_ALGOS = ("iql", "vdn", "qmix")
PPO_ALGOS = ("mappo", "ippo")
ALGOS = VALUE_ALGOS + PPO_ALGOS
COMPARISONS = ("ddqn", "follow", "random", "scripted")
NO_TRAINING = "-"

# Teammate conditions: name -> env config fields of the scripted robots.
TEAMMATES: dict[str, dict[str, Any]] = {
    "fl-orca": {},
    "fl-orca-paper": {"policy_params": {"variant": "paper"}},
    "goal-orca": {"scripted_policy": "goal-orca"},
}
TRAIN_TEAMMATES = "fl-orca"


@dataclass(frozen=True)
class MARLPreset:
    """A multi-agent study.

    Attributes:
        name: Preset name (part of every row's key).
        teams: Training teams (``SETUP/kK/PLACEMENT``).
        algos: Algorithms trained on every team.
        repetitions: Independent trainings per (algorithm, team).
        episodes: Test episodes per run.
        teammates: Teammate conditions each team is tested among (ad hoc).
        extra_tests: Teams every trained team is also tested on (training
            teammates): other compositions, larger setups.
        comparisons: Policies tested on every test beside the trained teams.
        value: Overrides of :class:`baselines.marl_value.MARLValueConfig`.
        ppo: Overrides of :class:`baselines.marl_ppo.MARLPPOConfig`.
        ddqn: Overrides of :class:`baselines.ddqn.DDQNConfig` (the single learner).
        seed: Base seed.
    """

    name: str
    teams: tuple[str, ...]
    algos: tuple[str, ...]
    repetitions: int
    episodes: int
    teammates: tuple[str, ...] = tuple(TEAMMATES)
    extra_tests: tuple[str, ...] = ()
    comparisons: tuple[str, ...] = COMPARISONS
    value: dict[str, Any] = field(default_factory=dict)
    ppo: dict[str, Any] = field(default_factory=dict)
    ddqn: dict[str, Any] = field(default_factory=dict)
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate names early."""
        for t in (*self.teams, *self.extra_tests):
            Team.parse(t)
        bad = [a for a in self.algos if a not in ALGOS]
        if bad:
            raise ValueError(f"algos must be among {ALGOS}: {bad}")
        bad = [c for c in self.teammates if c not in TEAMMATES]
        if bad:
            raise ValueError(f"teammates must be among {tuple(TEAMMATES)}: {bad}")
        bad = [c for c in self.comparisons if c not in COMPARISONS]
        if bad:
            raise ValueError(f"comparisons must be among {COMPARISONS}: {bad}")

    def tests_for(self, team: str) -> list[tuple[str, str]]:
        """(test team, teammates) of a team trained on ``team``."""
        own = [(team, c) for c in self.teammates]
        return own + [(t, TRAIN_TEAMMATES) for t in self.extra_tests if t != team]

    def all_tests(self) -> list[tuple[str, str]]:
        """Every (test team, teammates) of the preset, in a stable order."""
        seen: dict[tuple[str, str], None] = {}
        for team in self.teams:
            for test in self.tests_for(team):
                seen[test] = None
        return list(seen)

    def ddqn_setup_for(self, test_team: str) -> Setup:
        """The setup of the single learner deployed on ``test_team``.

        The test team's own setup if a training team has it, else the largest
        training setup it extends.
        """
        target = Team.parse(test_team).setup
        setups = sorted({Team.parse(t).setup for t in self.teams})
        if target in setups:
            return target
        smaller = [s for s in setups if target.is_larger_or_equal(s)]
        return (smaller or setups)[-1]


_VALUE_TINY = {
    "total_frames": 300,
    "init_random_frames": 100,
    "frames_per_batch": 50,
    "updates_per_batch": 2,
    "batch_size": 32,
    "eval_episodes": 0,
}
MARL_PRESETS: dict[str, MARLPreset] = {
    "marl-tiny": MARLPreset(  # for tests: seconds
        name="marl-tiny",
        teams=("5x2/k2/one-per-group",),
        algos=("iql", "qmix", "mappo"),
        repetitions=1,
        episodes=2,
        teammates=("fl-orca", "goal-orca"),
        extra_tests=("5x2/k1/random",),
        value=_VALUE_TINY,
        ppo={
            "total_frames": 400,
            "frames_per_batch": 200,
            "epochs": 1,
            "eval_episodes": 0,
        },
        ddqn={**_VALUE_TINY, "eval_every": 10_000},
    ),
    "marl": MARLPreset(  # 57 minutes on 2 cores with --workers 2 (measured)
        name="marl",
        teams=(
            "5x2/k2/one-per-group",
            "5x2/k4/one-per-group",
            "5x3/k3/one-per-group",
            "5x2/k5/one-group",
            "5x2/k10/random",  # the whole swarm learns
        ),
        algos=ALGOS,
        repetitions=3,
        episodes=50,
        extra_tests=("5x2/k1/random", "10x2/k2/one-per-group"),
        value={"total_frames": 40_000, "eval_episodes": 0},
        ppo={"total_frames": 60_000, "eval_episodes": 0},
        ddqn={"total_frames": 40_000, "eval_every": 40_000, "eval_episodes": 0},
    ),
}


# -- database ----------------------------------------------------------------------

COLUMNS = (
    ("preset", "TEXT"),
    ("policy", "TEXT"),
    ("train_team", "TEXT"),
    ("repetition", "INTEGER"),
    ("test_team", "TEXT"),
    ("teammates", "TEXT"),
    ("episodes", "INTEGER"),
    ("learner_episodes", "INTEGER"),
    ("success", "INTEGER"),
    ("collision", "INTEGER"),
    ("lost", "INTEGER"),
    ("captured", "INTEGER"),
    ("timeout", "INTEGER"),
    ("team_success", "REAL"),
    ("mean_steps", "REAL"),
    ("mean_return", "REAL"),
    ("mean_segregated", "REAL"),
    ("mean_contacts", "REAL"),
    ("train_frames", "INTEGER"),
    ("train_seconds", "REAL"),
    ("train_fps", "REAL"),
    ("eval_seconds", "REAL"),
    ("eval_seed", "INTEGER"),
    ("outcomes", "TEXT"),  # JSON: per episode, every learner's outcome code
    ("created", "REAL"),
    ("env_version", "TEXT"),
)
KEY = ("preset", "policy", "train_team", "repetition", "test_team", "teammates")


def connect(db: str | Path) -> sqlite3.Connection:
    """The runner's database with the ``marl_runs`` table added if needed."""
    from baselines.runner import connect as connect_runs

    con = connect_runs(db)
    cols = ", ".join(f"{n} {t}" for n, t in COLUMNS)
    con.execute(
        f"CREATE TABLE IF NOT EXISTS marl_runs ({cols}, UNIQUE ({', '.join(KEY)}))"
    )
    con.commit()
    return con


def done_keys(con: sqlite3.Connection, preset: str) -> set[tuple[Any, ...]]:
    """Keys of the rows of ``preset`` already there."""
    cur = con.execute(
        f"SELECT {', '.join(KEY)} FROM marl_runs WHERE preset = ?", (preset,)
    )
    return {tuple(r) for r in cur}


def insert_row(con: sqlite3.Connection, row: dict[str, Any]) -> bool:
    """Insert one row in its own transaction; False if its key was there."""
    names = [n for n, _ in COLUMNS]
    with con:
        cur = con.execute(
            f"INSERT OR IGNORE INTO marl_runs ({', '.join(names)}) "
            f"VALUES ({', '.join('?' for _ in names)})",
            [row.get(n) for n in names],
        )
    return cur.rowcount == 1


def read_rows(db: str | Path, preset: str | None = None) -> list[dict[str, Any]]:
    """Every ``marl_runs`` row (of ``preset``, if given) as a dict."""
    con = connect(db)
    con.row_factory = sqlite3.Row
    try:
        q = "SELECT * FROM marl_runs" + (" WHERE preset = ?" if preset else "")
        return [dict(r) for r in con.execute(q, (preset,) if preset else ())]
    finally:
        con.close()


# -- tasks ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MARLTask:
    """Train (or load) one policy and run its tests, or test a comparison policy.

    Attributes:
        preset: Preset name.
        policy: An algorithm of :data:`ALGOS`, or one of :data:`COMPARISONS`.
        train_team: Training team (``-`` for heuristics and the scripted swarm;
            ``SETUP/k1/random`` for the single-learner DDQN).
        repetition: Repetition index.
        tests: (test team, teammates) pairs still missing.
        episodes: Episodes per test.
        seed: Training / policy seed.
        overrides: Config overrides of the trained algorithm.
        checkpoint: Checkpoint file (loaded if it exists, else written after
            training by local workers).
        preloaded: The checkpoint itself, for workers without our disk (Ray).
    """

    preset: str
    policy: str
    train_team: str
    repetition: int
    tests: tuple[tuple[str, str], ...]
    episodes: int
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)
    checkpoint: str | None = None
    preloaded: dict[str, Any] | None = None


def eval_seed(preset: MARLPreset, repetition: int, test: str, teammates: str) -> int:
    """The first episode seed of a test: shared by every policy (common numbers)."""
    return (
        derive_seed("marl-eval", preset.seed, repetition, test, teammates)
        % 1_000_000_000
    )


def plan(preset: MARLPreset, done: set[tuple[Any, ...]], out: Path) -> list[MARLTask]:
    """Missing tasks, repetition by repetition (rep 0 of everything first)."""
    tasks = []

    def missing(
        policy: str, train: str, rep: int, tests: Iterable[tuple[str, str]]
    ) -> tuple:
        return tuple(
            (t, c)
            for t, c in tests
            if (preset.name, policy, train, rep, t, c) not in done
        )

    for rep in range(preset.repetitions):
        for team in preset.teams:
            for algo in preset.algos:
                tests = missing(algo, team, rep, preset.tests_for(team))
                if tests:
                    slug = team.replace("/", "_")
                    tasks.append(
                        MARLTask(
                            preset=preset.name,
                            policy=algo,
                            train_team=team,
                            repetition=rep,
                            tests=tests,
                            episodes=preset.episodes,
                            seed=derive_seed(
                                "marl-train", preset.seed, algo, team, rep
                            ),
                            overrides=dict(
                                preset.value if algo in VALUE_ALGOS else preset.ppo
                            ),
                            checkpoint=str(
                                out
                                / "checkpoints"
                                / f"{preset.name}-{algo}-{slug}-r{rep}.pt"
                            ),
                        )
                    )
        all_tests = preset.all_tests()
        if "ddqn" in preset.comparisons:
            by_setup: dict[Setup, list[tuple[str, str]]] = defaultdict(list)
            for t, c in all_tests:
                by_setup[preset.ddqn_setup_for(t)].append((t, c))
            for setup, tests_ in by_setup.items():
                train = f"{setup.name}/k1/random"
                tests = missing("ddqn", train, rep, tests_)
                if tests:
                    tasks.append(
                        MARLTask(
                            preset=preset.name,
                            policy="ddqn",
                            train_team=train,
                            repetition=rep,
                            tests=tests,
                            episodes=preset.episodes,
                            seed=derive_seed(
                                "marl-train", preset.seed, "ddqn", train, rep
                            ),
                            overrides=dict(preset.ddqn),
                            checkpoint=str(
                                out
                                / "checkpoints"
                                / f"{preset.name}-ddqn-{setup.name}-r{rep}.pt"
                            ),
                        )
                    )
        for name in preset.comparisons:
            if name == "ddqn":
                continue
            tests = missing(name, NO_TRAINING, rep, all_tests)
            if tests:
                tasks.append(
                    MARLTask(
                        preset=preset.name,
                        policy=name,
                        train_team=NO_TRAINING,
                        repetition=rep,
                        tests=tests,
                        episodes=preset.episodes,
                        seed=derive_seed("marl-heuristic", preset.seed, name, rep),
                    )
                )
    return tasks


def _load(path: str | None) -> dict[str, Any] | None:
    if not path or not Path(path).exists():
        return None
    import torch

    ckpt: dict[str, Any] = torch.load(path, map_location="cpu", weights_only=True)
    return ckpt


def _trained(task: MARLTask) -> tuple[dict[str, Any], bool]:
    """The task's checkpoint: preloaded, loaded, or trained now (then saved).

    A checkpoint on disk is reused only if it was trained with this task's
    seed and config overrides; anything else is an error, not a silent reuse.
    """
    common = {"seed": task.seed, "progress": False, "tensorboard": False}
    ckpt = task.preloaded or _load(task.checkpoint)
    if ckpt is not None:
        cfg = ckpt.get("config", {})
        want = {**task.overrides, "seed": task.seed}
        if task.policy != "ddqn":
            want.update(algo=task.policy, team=task.train_team)
        bad = {k: (cfg.get(k), v) for k, v in want.items() if cfg.get(k) != v}
        if bad:
            raise ValueError(
                f"checkpoint {task.checkpoint} was trained with other settings "
                f"(field: (saved, wanted)) {bad}: delete it or use another --out"
            )
        return ckpt, False
    if task.policy in VALUE_ALGOS:
        from baselines.marl_value import MARLValueConfig
        from baselines.marl_value import train as train_value

        ckpt = train_value(
            MARLValueConfig(
                **{
                    **task.overrides,
                    **common,
                    "algo": task.policy,
                    "team": task.train_team,
                }
            )
        )
    elif task.policy in PPO_ALGOS:
        from baselines.marl_ppo import MARLPPOConfig
        from baselines.marl_ppo import train as train_ppo

        ckpt = train_ppo(
            MARLPPOConfig(
                **{
                    **task.overrides,
                    **common,
                    "algo": task.policy,
                    "team": task.train_team,
                }
            )
        )
    else:  # the single-learner DDQN among scripted robots
        from baselines.ddqn import DDQNConfig
        from baselines.ddqn import train as train_ddqn

        setup = Team.parse(task.train_team).setup
        ckpt = train_ddqn(
            DDQNConfig(**{**task.overrides, **common, "setup": setup.name})
        )
    return ckpt, True


def _policy(
    task: MARLTask, ckpt: dict[str, Any] | None, seed: int
) -> TeamPolicy | None:
    """The team policy of a test (``None``: the scripted swarm)."""
    if task.policy == "scripted":
        return None
    if task.policy in ("random", "follow"):
        from baselines.heuristics import make_heuristic

        return per_learner(make_heuristic(task.policy, seed=seed))
    assert ckpt is not None
    if task.policy == "ddqn":
        from baselines.ddqn import policy_from_checkpoint as ddqn_policy

        return per_learner(ddqn_policy(ckpt))
    from baselines.marl_value import policy_from_checkpoint

    return policy_from_checkpoint(ckpt, seed=seed)


def run_marl_task(task: MARLTask, seeds: dict[tuple[str, str], int]) -> dict[str, Any]:
    """Do one task (in a worker); return its rows and, if trained, its checkpoint."""
    from baselines.runner import env_version

    ckpt: dict[str, Any] | None = None
    trained = False
    extra: dict[str, Any] = {}
    if task.policy in ALGOS or task.policy == "ddqn":
        ckpt, trained = _trained(task)
        extra = {
            "train_frames": ckpt["frames"],
            "train_seconds": ckpt["train_seconds"],
            "train_fps": ckpt["fps"],
        }
        if trained and task.checkpoint:  # local workers share the driver's disk
            _save(ckpt, task.checkpoint)
            trained = False
    rows = []
    version = env_version()
    for test, mates in task.tests:
        t0 = time.perf_counter()
        seed = seeds[(test, mates)]
        team = Team.parse(test)
        fields = dict(TEAMMATES[mates])
        if ckpt is not None:  # test under the sensing and observation it trained on
            fields.update(
                sensing=ckpt["config"]["sensing"],
                observation=ckpt["config"]["observation"],
            )
        policy = _policy(task, ckpt, derive_seed("act", task.seed, test, mates))
        if policy is None:
            records = evaluate_scripted(team, task.episodes, seed=seed, **fields)
        else:
            records = evaluate_team(policy, team, task.episodes, seed=seed, **fields)
        s = summarise_team(records)
        rows.append(
            {
                "preset": task.preset,
                "policy": task.policy,
                "train_team": task.train_team,
                "repetition": task.repetition,
                "test_team": test,
                "teammates": mates,
                **{
                    k: s[k]
                    for k in ("episodes", "learner_episodes", "success", "collision")
                },
                **{k: s[k] for k in ("lost", "captured", "timeout", "team_success")},
                "mean_steps": s["mean_steps"],
                "mean_return": s["mean_return"] if policy is not None else None,
                "mean_segregated": s["mean_segregated"],
                "mean_contacts": s["mean_contacts"],
                "eval_seconds": time.perf_counter() - t0,
                "eval_seed": seed,
                "outcomes": json.dumps([list(r.outcomes) for r in records]),
                "created": time.time(),
                "env_version": version,
                **extra,
            }
        )
    return {"task": task, "rows": rows, "checkpoint": ckpt if trained else None}


def _save(ckpt: dict[str, Any], path: str | Path) -> None:
    import torch

    atomic_write(path, lambda tmp: torch.save(ckpt, tmp))


def run_marl_preset(
    preset: MARLPreset,
    out: str | Path,
    *,
    db: str | Path | None = None,
    workers: int = 1,
    ray_address: str | None = None,
    max_tasks: int | None = None,
    log: Any = sys.stderr,
) -> dict[str, int]:
    """Run every missing task of ``preset`` (as :func:`baselines.runner.run_preset`)."""
    from baselines.runner import _execute_inline, _execute_pool, _execute_ray

    out = Path(out)
    db = Path(db) if db is not None else out / "segswarm.sqlite"
    con = connect(db)
    try:
        tasks = plan(preset, done_keys(con, preset.name), out)
        if max_tasks is not None:
            tasks = tasks[:max_tasks]
        if ray_address is not None:  # ship saved checkpoints; workers send theirs back
            tasks = [
                dataclasses.replace(t, preloaded=_load(t.checkpoint), checkpoint=None)
                if t.checkpoint
                else t
                for t in tasks
            ]
        jobs = [
            (t, {(x, c): eval_seed(preset, t.repetition, x, c) for x, c in t.tests})
            for t in tasks
        ]
        print(
            f"[{preset.name}] {len(tasks)} tasks, "
            f"{sum(len(t.tests) for t in tasks)} runs to do -> {db}",
            file=log,
        )
        if ray_address is not None:
            results = _execute_ray(jobs, ray_address, run_marl_task)
        elif workers <= 0:
            results = _execute_inline(jobs, run_marl_task)
        else:
            results = _execute_pool(jobs, workers, run_marl_task)
        inserted = skipped = 0
        t0 = time.perf_counter()
        by_key = {
            (t.policy, t.train_team, t.repetition): t for t in plan(preset, set(), out)
        }
        for i, res in enumerate(results, 1):
            task = res["task"]
            if res["checkpoint"] is not None:
                target = by_key.get((task.policy, task.train_team, task.repetition))
                if target is not None and target.checkpoint:
                    _save(res["checkpoint"], target.checkpoint)
            for row in res["rows"]:
                ok = insert_row(con, row)
                inserted += ok
                skipped += not ok
            print(
                f"[{preset.name}] {i}/{len(tasks)} {task.policy} "
                f"train={task.train_team} "
                f"rep={task.repetition}: {len(res['rows'])} runs "
                f"({time.perf_counter() - t0:.0f} s)",
                file=log,
                flush=True,
            )
        return {
            "tasks": len(tasks),
            "inserted": inserted,
            "skipped_duplicates": skipped,
        }
    finally:
        con.close()


# -- report -----------------------------------------------------------------------


@dataclass
class Pooled:
    """Learner-episodes pooled over repetitions of one (policy, test, teammates)."""

    n: int = 0
    success: int = 0
    collision: int = 0
    lost: int = 0
    captured: int = 0
    timeout: int = 0
    team_success: list[float] = field(default_factory=list)
    segregated: list[float] = field(default_factory=list)
    contacts: list[float] = field(default_factory=list)
    train_seconds: list[float] = field(default_factory=list)
    rep_rates: list[float] = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Pooled success rate."""
        return self.success / self.n if self.n else float("nan")


def pool(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str, str], Pooled]:
    """(policy, test team, teammates) -> counts pooled over trainings and reps."""
    out: dict[tuple[str, str, str], Pooled] = defaultdict(Pooled)
    for r in sorted(rows, key=lambda r: (r["repetition"], r["train_team"])):
        c = out[(r["policy"], r["test_team"], r["teammates"])]
        n = int(r["learner_episodes"])
        c.n += n
        for k in ("success", "collision", "lost", "captured", "timeout"):
            setattr(c, k, getattr(c, k) + int(r[k]))
        c.team_success.append(float(r["team_success"]))
        c.segregated.append(float(r["mean_segregated"]))
        c.contacts.append(float(r["mean_contacts"]))
        if r.get("train_seconds") is not None:
            c.train_seconds.append(float(r["train_seconds"]))
        c.rep_rates.append(int(r["success"]) / max(n, 1))
    return dict(out)


def _own_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Trained teams on their own training team only; comparison policies everywhere."""
    return [
        r for r in rows if r["policy"] not in ALGOS or r["test_team"] == r["train_team"]
    ]


def _teams(names: Iterable[str]) -> list[str]:
    """Distinct team names, by groups, robots per group, learners, placement."""

    def key(name: str) -> tuple[int, int, int, str]:
        t = Team.parse(name)
        return (t.setup.groups, t.setup.robots, t.learners, t.placement)

    return sorted(set(names), key=key)


def markdown(rows: list[dict[str, Any]]) -> str:
    """The study's tables: main (per team), ad hoc (teammates), compositions."""
    from baselines.analysis import fisher_p, wilson_interval

    cells = pool(_own_rows(rows))
    policies = [p for p in (*ALGOS, *COMPARISONS) if any(k[0] == p for k in cells)]
    trained_teams = _teams(r["train_team"] for r in rows if r["policy"] in ALGOS)
    lines: list[str] = []

    def pct(x: float) -> str:
        return "-" if x != x else f"{100 * x:.0f}"

    def p_str(p: float) -> str:
        if p != p:
            return "-"
        return "<1e-300" if p == 0 else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")

    for team in trained_teams:
        lines += [
            f"### {team} (teammates: {TRAIN_TEAMMATES})",
            "",
            "| policy | success % [99% CI] | vs random p | team success % "
            "| collision % | lost % | captured % | timeout % | segregated % "
            "| contacts/ep | train s | per rep % |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        rnd = cells.get(("random", team, TRAIN_TEAMMATES))
        for pol in policies:
            c = cells.get((pol, team, TRAIN_TEAMMATES))
            if c is None or not c.n:
                continue
            lo, hi = wilson_interval(c.success, c.n)
            p = float("nan")
            if rnd is not None and pol != "random":
                p = fisher_p(c.success, c.n, rnd.success, rnd.n)
            train_s = f"{np.mean(c.train_seconds):.0f}" if c.train_seconds else "-"
            lines.append(
                f"| {pol} | {pct(c.rate)} [{pct(lo)}, {pct(hi)}] | {p_str(p)} | "
                f"{pct(float(np.mean(c.team_success)))} | {pct(c.collision / c.n)} | "
                f"{pct(c.lost / c.n)} | {pct(c.captured / c.n)} | "
                f"{pct(c.timeout / c.n)} | "
                f"{pct(float(np.mean(c.segregated)))} | {np.mean(c.contacts):.2f} | "
                f"{train_s} | {'/'.join(pct(x) for x in c.rep_rates)} |"
            )
        lines.append("")
    mates = list(dict.fromkeys(r["teammates"] for r in rows))
    if len(mates) > 1:
        lines += [
            "### Ad hoc: the same teams among other teammates (success %)",
            "",
            "| policy | team | " + " | ".join(mates) + " |",
            "| --- | --- | " + " | ".join("---" for _ in mates) + " |",
        ]
        for team in trained_teams:
            for pol in policies:
                vals = [cells.get((pol, team, m)) for m in mates]
                if all(v is None for v in vals):
                    continue
                lines.append(
                    f"| {pol} | {team} | "
                    + " | ".join(pct(v.rate) if v else "-" for v in vals)
                    + " |"
                )
        lines.append("")
    extras = [t for t in _teams(r["test_team"] for r in rows) if t not in trained_teams]
    if extras:
        lines += [
            "### Compositions: trained teams tested on other teams (success %)",
            "",
            "Rows: the policy and the team it trained on; columns: the test team.",
            "",
            "| policy | trained on | " + " | ".join(extras) + " |",
            "| --- | --- | " + " | ".join("---" for _ in extras) + " |",
        ]
        for pol in policies:
            trains = sorted(
                {
                    r["train_team"]
                    for r in rows
                    if r["policy"] == pol and r["test_team"] in extras
                }
            )
            for tr in trains:
                sub = pool(
                    r
                    for r in rows
                    if r["policy"] == pol
                    and r["train_team"] == tr
                    and r["test_team"] in extras
                )
                lines.append(
                    f"| {pol} | {tr} | "
                    + " | ".join(
                        pct(sub[(pol, t, TRAIN_TEAMMATES)].rate)
                        if (pol, t, TRAIN_TEAMMATES) in sub
                        else "-"
                        for t in extras
                    )
                    + " |"
                )
        lines.append("")
    versions = sorted({str(r.get("env_version")) for r in rows})
    lines.append(f"Rows: {len(rows)}; env version(s): {', '.join(versions)}.")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], out: str | Path) -> list[Path]:
    """Success per policy on every training team (99% CI), and the ad-hoc bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.analysis import wilson_interval

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cells = pool(_own_rows(rows))
    teams = _teams(r["train_team"] for r in rows if r["policy"] in ALGOS)
    policies = [p for p in (*ALGOS, *COMPARISONS) if any(k[0] == p for k in cells)]
    paths = []
    for mates, fname in (
        (TRAIN_TEAMMATES, "marl-success.png"),
        (None, "marl-adhoc.png"),
    ):
        groups = (
            [(t, TRAIN_TEAMMATES) for t in teams]
            if mates
            else [(t, m) for t in teams for m in TEAMMATES if m != TRAIN_TEAMMATES]
        )
        groups = [g for g in groups if any((p, *g) in cells for p in policies)]
        if not groups:
            continue
        fig, ax = plt.subplots(figsize=(3 + (1.6 if mates else 1.1) * len(groups), 3.4))
        width = 0.8 / len(policies)
        xs = np.arange(len(groups))
        for j, pol in enumerate(policies):
            cs = [cells.get((pol, *g)) for g in groups]
            rate = np.array([c.rate if c else np.nan for c in cs])
            ci = [
                wilson_interval(c.success, c.n) if c else (np.nan, np.nan) for c in cs
            ]
            lo = np.array([x[0] for x in ci])
            hi = np.array([x[1] for x in ci])
            ax.bar(xs + j * width, 100 * rate, width, label=pol)
            ax.errorbar(
                xs + j * width,
                100 * rate,
                yerr=100 * np.clip([rate - lo, hi - rate], 0, None),
                fmt="none",
                ecolor="black",
                capsize=1.5,
                lw=0.7,
            )
        ax.set_xticks(xs + 0.4 - width / 2)
        ax.set_xticklabels([t if mates else f"{t}\n{m}" for t, m in groups], fontsize=7)
        ax.set_ylabel("learner success %")
        ax.set_ylim(0, 105)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        ax.set_title(
            "k learners per team" if mates else "ad hoc: other teammates", fontsize=9
        )
        fig.tight_layout()
        path = out / fname
        atomic_write(path, functools.partial(_savefig, fig))
        plt.close(fig)
        paths.append(path)
    return paths


def _write_text(text: str, tmp: str) -> None:
    Path(tmp).write_text(text)


def _savefig(fig: Any, tmp: str) -> None:
    fig.savefig(tmp, dpi=120, format="png")


def report(db: str | Path, out: str | Path, preset: str | None = None) -> str:
    """Tables (``out/marl-results.md``, returned) and figures of a MARL study."""
    rows = read_rows(db, preset)
    if not rows:
        return "no MARL results in the database"
    text = markdown(rows)
    out = Path(out)
    atomic_write(out / "marl-results.md", functools.partial(_write_text, text))
    plot(rows, out)
    return text
