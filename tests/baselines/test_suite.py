"""The suite's floors and ceilings (baselines.studies.suite.floors) at a tiny size."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from baselines.scoring.heuristics import HEURISTICS
from baselines.studies.suite import cli as suite_cli
from baselines.studies.suite import floors as suite
from segswarm.tasks import TASKS, Score

# Short episodes on a small world: seconds, not minutes.
TINY = dataclasses.replace(
    TASKS["no-goal"],
    name="tiny-no-goal",
    fields={**TASKS["no-goal"].fields, "max_steps": 40},
    setups=("3x2",),
)


@pytest.fixture(scope="module")
def cell():
    return suite.measure_cell(TINY, "3x2", 3)


def test_a_cell_pairs_every_applicable_heuristic_and_both_ceilings(cell):
    # No goal action and no goal in the observation: "goal" cannot act.
    assert set(cell["policies"]) == (set(HEURISTICS) - {"goal"}) | set(suite.CEILINGS)
    for result in cell["policies"].values():
        assert len(result["codes"]) == 3
        assert sum(result["outcomes"].values()) == 3


def test_score_is_the_best_heuristic_and_the_ceilings(cell):
    s = suite.score(cell)
    heur = {k: v["success"] for k, v in cell["policies"].items() if "ceiling" not in k}
    assert s["floor"] == max(heur.values()) and s["heuristics"] == heur
    assert s["ceiling"] == cell["policies"]["ceiling"]["success"]
    Score(**s)  # the stored form loads as the tasks' Score


def test_stored_scores_and_table(cell, tmp_path):
    content = suite.stored_scores({"cells": [cell]}, "test")
    assert content["meta"]["episodes"] == 3 and content["meta"]["note"] == "test"
    assert set(content["tasks"]["tiny-no-goal"]) == {"3x2"}
    table = suite.format_table([cell])
    assert "tiny-no-goal" in table and "—" in table  # goal column empty
    assert "| tiny-no-goal | 3r×2g |" in table


def test_floors_command_runs_on_the_engine_resumes_and_stores(tmp_path, monkeypatch):
    monkeypatch.setitem(suite.TASKS, TINY.name, TINY)
    args = ["floors", "--task", TINY.name, "--episodes", "2", "--out", str(tmp_path)]
    args += ["--workers", "0"]  # the tiny task is registered in this process only
    assert suite_cli.main(args) == 0
    db = tmp_path / "floors.sqlite"
    first = suite.floor_cells(db, "floors-e2-s1000")
    assert [(c["task"], c["setup"]) for c in first] == [(TINY.name, "3x2")]
    assert set(first[0]["policies"]) == (set(HEURISTICS) - {"goal"}) | set(
        suite.CEILINGS
    )
    assert suite_cli.main(args) == 0  # nothing left to do: the same rows
    assert suite.floor_cells(db, "floors-e2-s1000") == first
    # The engine's cell is measure_cell's on the same episodes (the row's seed).
    again = suite.measure_cell(
        TINY, "3x2", 2, seed=first[0]["seed"], policies=("ceiling",)
    )
    assert (
        again["policies"]["ceiling"]["codes"]
        == (first[0]["policies"]["ceiling"]["codes"])
    )
    target = tmp_path / "scores.json"
    store = ["store", "--db", str(db), "--preset", "floors-e2-s1000"]
    suite_cli.main([*store, "--to", str(target)])
    stored = json.loads(target.read_text())
    assert Score(**stored["tasks"][TINY.name]["3x2"]).episodes == 2
    with pytest.raises(SystemExit, match="no rows of preset 'floors-e9-s1'"):
        suite_cli.main(["table", "--db", str(db), "--preset", "floors-e9-s1"])


def test_normalise_uses_the_stored_scores():
    measured = [t for t in TASKS.values() if t.scores]
    if not measured:
        pytest.skip("no stored scores")
    task = measured[0]
    setup, s = next(iter(task.scores.items()))
    if s.ceiling - s.floor < 0.05:
        assert math.isnan(suite.normalise(task.name, setup, 1.0))
    else:
        assert suite.normalise(task.name, setup, s.ceiling) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no stored"):
        suite.normalise(task.name, "99x9", 0.5)
