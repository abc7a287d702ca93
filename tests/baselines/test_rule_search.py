"""The searched floor as a learner: budget, seeds, choice, and the suite study."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from baselines.engine import grid
from baselines.learners import get_learner
from baselines.learners.rule_search import (
    RuleSearchConfig,
    _seed_source,
    start_vector,
    train,
    train_config,
)
from baselines.scoring.rules import DEFAULTS
from baselines.scoring.search import HELD_OUT_SEEDS, TRAIN_SEEDS

pytest.importorskip("cma")

TINY = {
    "task": "unassisted",
    "total_frames": 1500,
    "population": 3,
    "episodes": 3,
    "selection": 4,
    "finalists": 1,
}


@pytest.fixture(scope="module")
def ckpt():
    return train(get_learner("rule-search").config(7, "5x1", TINY))


def test_the_search_is_deterministic_and_stops_at_its_frame_budget(ckpt):
    again = train(get_learner("rule-search").config(7, "5x1", TINY))
    assert again["params"] == ckpt["params"] and again["kept"] == ckpt["kept"]
    frames = [h["frames"] for h in ckpt["history"]]
    # Generations run until the budget is reached, not one more.
    assert frames[-1] >= TINY["total_frames"] > frames[-2]
    assert ckpt["frames"] >= frames[-1]  # the final selection comes on top
    other = train(get_learner("rule-search").config(8, "5x1", TINY))
    # Another seed searches on other episodes (its pick may still be the start).
    assert [h["best"] for h in other["history"]] != [h["best"] for h in ckpt["history"]]


def test_the_kept_policy_is_the_best_on_the_selection_episodes(ckpt):
    scores = ckpt["selection_objective"]
    assert {"search", "start"} <= set(scores) and "random" not in scores
    assert scores[ckpt["choice"]] == max(scores.values())
    rule = ckpt["choice"] in ("search", "start")
    assert ckpt["kept"] == ("rule" if rule else ckpt["choice"])
    if ckpt["choice"] == "start":
        assert ckpt["params"] == start_vector("unassisted", "prior").tolist()


def test_a_search_starts_from_the_prior_rule_of_its_task():
    prior = start_vector("paper", "prior")
    assert prior.shape == DEFAULTS.shape and not np.array_equal(prior, DEFAULTS)
    assert np.array_equal(start_vector("paper", "defaults"), DEFAULTS)
    assert np.array_equal(start_vector("crowded", "prior"), DEFAULTS)  # none stored
    with pytest.raises(ValueError, match="start must be one of"):
        RuleSearchConfig(start="best")


def test_training_seeds_are_apart_from_every_test_seed():
    seeds = _seed_source(3)
    drawn = [s for g in range(20) for s in seeds(g, 50)]
    assert min(drawn) >= TRAIN_SEEDS > 10**9 + 10**4  # tests: below 1e9 + episodes
    assert max(drawn) < HELD_OUT_SEEDS
    again = _seed_source(3)  # the same run seed draws the same episodes
    assert drawn == [s for g in range(20) for s in again(g, 50)]


def test_the_search_trains_in_the_tasks_training_world():
    cfg = train_config(RuleSearchConfig(setup="10x3", task="ad-hoc"))
    import segswarm

    want = segswarm.get_task("ad-hoc").config("train", "10x3")
    assert (cfg.n_robots, cfg.observation, cfg.action_set) == (
        want.n_robots,
        want.observation,
        want.action_set,
    )
    with pytest.raises(ValueError, match="population must be >= 2"):
        RuleSearchConfig(population=1)


def test_the_kept_rule_acts_as_its_checkpoint_says(ckpt):
    policy = get_learner("rule-search").policy(ckpt, 0)
    obs = np.zeros(16)
    obs[3] = 2.0  # two mates in sector 3, ring 1
    assert policy(obs) in range(ckpt["n_actions"])
    assert policy(obs) == policy(obs.copy())  # memoryless, deterministic


def test_rule_search_runs_through_the_suite_study(tmp_path):
    from baselines.studies.suite.presets import SUITE_PRESETS
    from baselines.studies.suite.study import STUDY

    preset = dataclasses.replace(
        SUITE_PRESETS["suite-tiny"],
        name="tiny-floor-search",
        cells=(("unassisted", "5x1"),),
        repetitions=1,
        learners=("rule-search",),
        heuristics=(),
        ceilings=(),
        settings={"rule-search": {k: v for k, v in TINY.items() if k != "task"}},
    )
    grid.run(STUDY, preset, tmp_path, workers=0)
    import sqlite3

    con = sqlite3.connect(tmp_path / grid.DB_NAME)
    rows = con.execute(
        "SELECT policy, train_frames, episodes FROM suite_runs"
    ).fetchall()
    con.close()
    assert len(rows) == 1 and rows[0][0] == "rule-search"
    assert rows[0][1] >= TINY["total_frames"] and rows[0][2] == 2
