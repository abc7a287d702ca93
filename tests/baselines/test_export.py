"""marl-eval export: every stored study's rows, read back against the database."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from baselines.cli import main

RESULTS = Path(__file__).parents[2] / "docs" / "results"


def _rows(db, sql):
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return con.execute(sql).fetchall()
    finally:
        con.close()


def test_the_suite_database_round_trips(tmp_path):
    db = RESULTS / "suite-v1" / "suite.sqlite"
    out = tmp_path / "suite.json"
    assert (
        main(["marl-eval", "--db", str(db), "--out", str(out), "--preset", "suite"])
        == 0
    )
    data = json.loads(out.read_text())
    assert list(data) == ["segswarm-suite"]
    rows = _rows(
        db,
        "SELECT task, setup, split, policy, repetition, success, episodes, "
        "train_frames FROM suite_runs WHERE preset = 'suite'",
    )
    assert rows
    for task, setup, split, policy, rep, success, episodes, frames in rows:
        name = f"{task}-{setup}" + ("" if split == "test" else "-train")
        run = data["segswarm-suite"][name][policy][f"run_{rep}"]
        got = run["absolute_metrics"]["success"]
        assert (len(got), sum(got)) == (episodes, success)
        assert run["step_0"]["step_count"] == (frames or 0)
        assert run["step_0"]["success"] == got
    runs = sum(len(r) for t in data["segswarm-suite"].values() for r in t.values())
    assert runs == len(rows)


def test_a_team_study_exports_learner_and_team_success(tmp_path):
    db = RESULTS / "marl" / "segswarm.sqlite"
    out = tmp_path / "marl.json"
    main(["marl-eval", "--db", str(db), "--out", str(out)])
    data = json.loads(out.read_text())
    rows = _rows(
        db,
        "SELECT preset, policy, train_team, repetition, test_team, teammates, "
        "success, learner_episodes, team_success, episodes FROM marl_runs",
    )
    for preset, policy, train, rep, test, mates, won, n, team, episodes in rows[:50]:
        algo = policy if train == "-" else f"{policy}@{train}"
        run = data[f"segswarm-{preset}"][f"{test}-{mates}"][algo][f"run_{rep}"]
        m = run["absolute_metrics"]
        assert (len(m["success"]), sum(m["success"])) == (n, won)
        assert len(m["team_success"]) == episodes
        assert sum(m["team_success"]) / episodes == pytest.approx(team)


def test_an_empty_database_is_refused(tmp_path):
    db = tmp_path / "empty.sqlite"
    sqlite3.connect(db).close()
    with pytest.raises(SystemExit, match="no valid rows"):
        main(["marl-eval", "--db", str(db), "--out", str(tmp_path / "x.json")])
