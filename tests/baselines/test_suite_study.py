"""The task-suite study: presets, plan, and a suite-tiny run end to end."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from baselines import run as experiment
from baselines.common import Setup
from baselines.engine import grid
from baselines.engine.results import read_rows
from baselines.studies.suite import study as suite_study
from baselines.studies.suite.presets import (
    LEARNERS,
    STANDARD,
    SUITE_PRESETS,
    SuitePreset,
    splits,
)
from baselines.studies.suite.study import SUITE_RUNS


def test_standard_preset_meets_the_protocol():
    p = SUITE_PRESETS["suite"]
    assert p.repetitions >= 10 and p.episodes >= 200
    for task in p.tasks:
        # The whole applicable floor family and the ceiling on every task.
        assert {"random", "follow", "follow-goal", "keeper", "ceiling"} <= set(
            p.policies(task)
        )
    # The standard budget, 10 x (200k + 300k) frames for each of two learners.
    assert p.learners == ("ddqn", "ppo")
    assert all(
        sum(p.total_frames(t, ln) * p.repetitions for t in p.tasks) == 5_000_000
        for ln in p.learners
    )


def test_the_standard_presets_cover_every_task_once_under_the_protocol():
    from segswarm.tasks import TASKS

    cells = [c for name in STANDARD for c in SUITE_PRESETS[name].cells]
    # each task exactly once, but for the candidates measured apart
    ladder = sorted(t for t in TASKS if not TASKS[t].candidate)
    assert sorted(t for t, _ in cells) == ladder
    assert {t for t in TASKS if TASKS[t].candidate} == {
        "unassisted-stay",
        "unassisted-doorway",
        "unassisted-doorway-stay",
        "unassisted-pillars-stay",
    }
    for task, setup in cells:
        assert setup in TASKS[task].setups, (task, setup)
    for name in STANDARD:
        p = SUITE_PRESETS[name]
        assert p.repetitions >= 10 and p.episodes >= 200, name
        assert p.learners == ("ddqn", "ppo"), name
        for task in p.tasks:
            assert {"random", "keeper", "ceiling"} <= set(p.policies(task))


def test_goal_is_left_out_where_the_task_has_no_goal_move():
    p = SuitePreset("x", cells=(("no-goal", "5x2"),), repetitions=1, episodes=1)
    assert "goal" not in p.policies("no-goal")
    assert splits("ad-hoc") == ("test", "train") and splits("paper") == ("test",)


def test_bad_preset_fields_are_refused_early():
    with pytest.raises(ValueError, match="task must be one of"):
        SuitePreset("x", cells=(("nope", "5x2"),), repetitions=1, episodes=1)
    with pytest.raises(ValueError, match="repetitions must be >= 1"):
        SuitePreset("x", cells=(("paper", "5x2"),), repetitions=0, episodes=1)
    with pytest.raises(ValueError, match="heuristics"):
        SuitePreset(
            "x", cells=(("paper", "5x2"),), repetitions=1, episodes=1, heuristics=("x",)
        )
    with pytest.raises(
        ValueError,
        match=r"learners: unknown learner 'sac' for seats='one': registered are",
    ):
        SuitePreset(
            "x", cells=(("paper", "5x2"),), repetitions=1, episodes=1, learners=("sac",)
        )


def test_each_learner_has_its_own_budget_and_training_seed(tmp_path):
    p = SuitePreset(
        "x",
        cells=(("paper", "5x2"),),
        repetitions=1,
        episodes=1,
        learners=("ddqn", "ppo"),
        settings={"ppo": {"total_frames": 1234}},
    )
    assert p.total_frames("paper", "ppo") == 1234
    assert p.total_frames("paper", "ddqn") == 200_000  # the task's budget
    tasks = {t.policy: t for t in suite_study.plan(p, set(), tmp_path)}
    assert tasks["ddqn"].seed != tasks["ppo"].seed
    assert tasks["ppo"].overrides["total_frames"] == 1234
    assert tasks["ppo"].checkpoint.endswith("x-ppo-paper-5x2-r0.pt")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A suite-tiny study's output folder (trained once for this module)."""
    pytest.importorskip("torchrl")
    out = tmp_path_factory.mktemp("suite") / "st"
    experiment.main(["--preset", "suite-tiny", "--out", str(out), "--workers", "0"])
    return out


def test_suite_tiny_end_to_end_pairs_every_policy_on_the_same_episodes(tiny):
    out = tiny
    rows = read_rows(out / "segswarm.sqlite", SUITE_RUNS, "suite-tiny")
    p = SUITE_PRESETS["suite-tiny"]
    want = {
        (t, s, sp, r, pol)
        for t, s in p.cells
        for sp in splits(t)
        for r in range(p.repetitions)
        for pol in (*p.policies(t), *LEARNERS)
    }
    assert {
        (r["task"], r["setup"], r["split"], r["repetition"], r["policy"]) for r in rows
    } == want
    # Common random numbers: one first seed per (cell, split, repetition).
    seeds: dict[tuple, set] = {}
    for r in rows:
        seeds.setdefault(
            (r["task"], r["setup"], r["split"], r["repetition"]), set()
        ).add(r["eval_seed"])
    assert all(len(v) == 1 for v in seeds.values())
    assert len({next(iter(v)) for v in seeds.values()}) == len(seeds)
    # The learners are kept, and their rows say where.
    for r in rows:
        if r["policy"] in LEARNERS:
            assert (out / r["checkpoint"]).is_file()
            assert r["train_frames"] >= 200
    assert (out / "index.md").is_file() and (out / "ad-hoc.md").is_file()
    page = (out / "ad-hoc.md").read_text()
    assert "held-out teammates (split test)" in page
    assert "training teammates (split train)" in page


def test_a_learner_shipped_without_our_disk_gets_the_rows_it_got_at_home(tiny):
    # A Ray worker gets the saved learner inside the task and no path; its rows
    # must still name the file the driver keeps it in, and equal the local run's.
    preset = SUITE_PRESETS["suite-tiny"]
    stored = read_rows(tiny / "segswarm.sqlite", SUITE_RUNS, "suite-tiny")
    home = {SUITE_RUNS.key_of(r): r for r in stored}
    task = next(t for t in suite_study.plan(preset, set(), tiny) if t.policy == "ppo")
    seeds = tuple(
        grid.eval_seed(suite_study.STUDY.seed_tag, preset.seed, task.repetition, *t)
        for t in task.tests
    )
    shipped = grid._ship(dataclasses.replace(task, seeds=seeds))
    assert shipped.checkpoint is None and shipped.preloaded is not None
    result = suite_study.run_task(shipped)
    assert result.checkpoint is None  # reused: nothing for the driver to save
    timing = ("eval_seconds", "created")
    for row in result.rows:
        want = home[SUITE_RUNS.key_of(row)]
        assert row["checkpoint"] == want["checkpoint"]
        assert (tiny / row["checkpoint"]).is_file()
        got = {k: v for k, v in row.items() if k not in timing and k in want}
        assert got == {k: want[k] for k in got}


@pytest.mark.parametrize(
    ("name", "change", "base_name", "learner"),
    [
        ("ablation-ppo-entropy", {"entropy_coef": 0.03}, "suite", "ppo"),
        ("ablation-ppo-lr", {"lr": 3e-4}, "suite", "ppo"),
        (
            "ablation-ppo-entropy-decay",
            {"entropy_coef": 0.03, "entropy_coef_end": 0.0},
            "suite",
            "ppo",
        ),
        (
            "ablation-ddqn-best",
            {"keep": "best", "eval_episodes": 20, "eval_every": 25_000},
            "suite-maps",
            "ddqn",
        ),
    ],
)
def test_an_ablation_preset_pairs_with_its_base_preset_run_for_run(
    tmp_path, name, change, base_name, learner
):
    base, variant = SUITE_PRESETS[base_name], SUITE_PRESETS[name]
    learners = {
        (t.train, t.repetition): t
        for t in suite_study.plan(base, set(), tmp_path)
        if t.policy == learner
    }
    tasks = suite_study.plan(variant, set(), tmp_path)
    cells = len(variant.cells)
    assert [t.policy for t in tasks] == [learner] * variant.repetitions * cells
    for t in tasks:
        b = learners[(t.train, t.repetition)]
        assert t.seed == b.seed and t.tests == b.tests  # same training seed, tests
        assert t.overrides == {**b.overrides, **change}
    # The engine seeds a test from (study, preset seed, repetition, test) only,
    # not the preset's name: equal seeds give the same test episodes.
    assert variant.seed == base.seed


@pytest.fixture
def tiny_copy(tiny, tmp_path):
    """A copy of the suite-tiny output folder, for a test to write into."""
    import shutil

    out = tmp_path / "st"
    shutil.copytree(tiny, out)
    return out


def test_double_dqn_retested_epsilon_greedy_on_its_own_episodes(tiny_copy):
    from baselines.common import make_gym_env
    from baselines.learners.nets import load_checkpoint
    from baselines.learners.nets import policy_from_checkpoint as greedy_of
    from baselines.learners.seat_batch import episode_seed
    from baselines.studies.suite.retest import retest
    from segswarm.tasks import get_task

    out = tiny_copy
    db = out / "segswarm.sqlite"
    stored = read_rows(db, SUITE_RUNS, "suite-tiny")
    assert retest(db, "suite-tiny", "epsilon", progress=False) == len(stored)
    again = read_rows(db, SUITE_RUNS, "suite-tiny@epsilon")
    first = {SUITE_RUNS.key_of(r)[1:]: r for r in stored}
    assert {SUITE_RUNS.key_of(r)[1:] for r in again} == set(first)
    learners: dict[tuple, list] = {}
    for r in again:
        want = first[SUITE_RUNS.key_of(r)[1:]]
        if r["policy"] != "ddqn":  # the other policies' rows, copied
            assert r == {**want, "preset": "suite-tiny@epsilon"}
            continue
        assert r["checkpoint"] == want["checkpoint"]
        learners.setdefault((r["task"], r["setup"], r["repetition"]), []).append(r)
    assert len(learners) == 2 * 2  # two cells, two repetitions

    def direct(rows, eps):
        # by hand (protocol 2): each episode's coin and random action from a
        # generator seeded by the training seed and the episode's reset seed
        rows = sorted(rows, key=lambda r: splits(r["task"]).index(r["split"]))
        ckpt = load_checkpoint(out / rows[0]["checkpoint"])
        greedy = greedy_of(ckpt)
        outcomes = []
        for r in rows:
            env = make_gym_env(
                Setup.parse(r["setup"]),
                **get_task(r["task"]).env_fields(r["split"], r["setup"]),
                sensing=ckpt["config"]["sensing"],
                observation=ckpt["config"]["observation"],
            )
            codes = []
            for s in range(r["eval_seed"], r["eval_seed"] + r["episodes"]):
                rng = np.random.default_rng(episode_seed(ckpt["config"]["seed"], s))
                obs, _ = env.reset(seed=s)
                done = False
                while not done:
                    act = greedy(obs)
                    if rng.random() < eps:
                        act = int(rng.integers(ckpt["n_actions"]))
                    obs, _, term, trunc, info = env.step(act)
                    done = term or trunc
                codes.append(int(info["outcome"]))
            env.close()
            outcomes.append(codes)
        return rows, outcomes, ckpt["config"]["eps_end"]

    moved = []
    for rows in learners.values():
        rows, greedy, eps = direct(rows, 0.0)
        home = [first[SUITE_RUNS.key_of(r)[1:]] for r in rows]
        # at eps = 0 it is the study's greedy test: the stored rows' episodes
        assert greedy == [json.loads(h["outcomes"]) for h in home]
        assert eps == 0.05  # the rate training ended at
        _, at_eps, _ = direct(rows, eps)
        assert at_eps == [json.loads(r["outcomes"]) for r in rows]
        moved += [
            r["mean_return"] != h["mean_return"]
            for r, h in zip(rows, home, strict=True)
        ]
    assert any(moved)  # the random actions changed some episodes


def test_kept_learners_retest_on_their_own_episodes(tiny_copy):
    from baselines.common import world_config
    from baselines.learners.nets import load_checkpoint, team_policy_from_checkpoint
    from baselines.learners.seat_batch import seat_batch
    from baselines.scoring.batched import evaluate as batched_evaluate
    from baselines.scoring.evaluate import evaluate
    from baselines.studies.suite.retest import retest
    from segswarm.tasks import get_task

    out = tiny_copy
    db = out / "segswarm.sqlite"
    stored = read_rows(db, SUITE_RUNS, "suite-tiny")
    # Sampling again with the training seed reproduces every stored row; the
    # other policies' rows are copied as they are.
    assert retest(db, "suite-tiny", "sample", progress=False) == len(stored)
    again = read_rows(db, SUITE_RUNS, "suite-tiny@sample")
    key = lambda r: SUITE_RUNS.key_of(r)[1:]  # noqa: E731
    first = {key(r): r for r in stored}
    assert {key(r) for r in again} == set(first)
    timing = ("eval_seconds", "created")
    for r in again:
        want = {**first[key(r)], "preset": "suite-tiny@sample"}
        if r["policy"] == "ppo":  # every column but the test's timing
            r = {k: v for k, v in r.items() if k not in timing}
            want = {k: v for k, v in want.items() if k not in timing}
        assert r == want, key(r)
    # Protocol 2: each episode's draws are its own, so the ad-hoc train split
    # tested alone, one world, reproduces its row; another run seed does not.
    assert {r["eval_protocol"] for r in stored} == {2}
    train = next(r for r in stored if r["policy"] == "ppo" and r["split"] == "train")
    ckpt = load_checkpoint(out / train["checkpoint"])
    world = world_config(
        {
            **Setup.parse(train["setup"]).env_fields(),
            **get_task("ad-hoc").env_fields("train", train["setup"]),
            "sensing": ckpt["config"]["sensing"],
            "observation": ckpt["config"]["observation"],
        }
    )
    seeds = range(train["eval_seed"], train["eval_seed"] + train["episodes"])
    for run_seed, same in ((ckpt["config"]["seed"], True), (1, False)):
        alone = batched_evaluate(
            seat_batch(team_policy_from_checkpoint(ckpt, mode="sample"), 1, run_seed),
            world,
            seeds,
            worlds=1,
        )
        got = (
            [x.outcome for x in alone],
            sum(x.steps for x in alone) / len(alone),
            sum(x.ret for x in alone) / len(alone),
        )
        want = (
            json.loads(train["outcomes"]),
            train["mean_steps"],
            train["mean_return"],
        )
        assert (got == want) == same, (run_seed, got, want)
    # Greedy: what a direct test of the argmax policy on those episodes gives.
    assert retest(db, "suite-tiny", "greedy", tasks=("ad-hoc",), progress=False) > 0
    greedy = read_rows(db, SUITE_RUNS, "suite-tiny@greedy")
    assert {r["task"] for r in greedy} == {"ad-hoc"}
    for r in greedy:
        if r["policy"] != "ppo":
            continue
        ckpt = load_checkpoint(out / r["checkpoint"])
        records = evaluate(
            team_policy_from_checkpoint(ckpt, mode="greedy"),
            Setup.parse(r["setup"]),
            r["episodes"],
            seed=r["eval_seed"],
            **get_task("ad-hoc").env_fields(r["split"], r["setup"]),
            sensing=ckpt["config"]["sensing"],
            observation=ckpt["config"]["observation"],
        )
        assert json.loads(r["outcomes"]) == [x.outcome for x in records]
    # It resumes: nothing is left to write.
    assert retest(db, "suite-tiny", "greedy", tasks=("ad-hoc",), progress=False) == 0
    with pytest.raises(ValueError, match="mode must be one of"):
        retest(db, "suite-tiny", "argmax")
    with pytest.raises(ValueError, match="no valid ppo rows"):
        retest(db, "nope", "greedy")
