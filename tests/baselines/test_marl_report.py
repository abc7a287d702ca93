"""The MARL tables from known rows: pooling, significance, ad hoc, compositions."""

from __future__ import annotations

import hashlib
import json
import sqlite3

import pytest

from baselines.engine import results
from baselines.studies.marl.report import markdown, pool, report
from baselines.studies.marl.study import MARL_RUNS, STUDY

TEAM = "5x2/k2/one-per-group"
SOLO = "5x2/k1/random"


def row(policy, train, test, mates, success, n=20, rep=0, **fails):
    counts = {k: fails.get(k, 0) for k in ("collision", "lost", "captured", "timeout")}
    counts["lost"] += n - success - sum(counts.values())
    return {
        "preset": "p",
        "policy": policy,
        "train_team": train,
        "repetition": rep,
        "test_team": test,
        "teammates": mates,
        "episodes": n // 2,
        "learner_episodes": n,
        "success": success,
        **counts,
        "team_success": (success // 2) / (n // 2),  # successes come first, in pairs
        "mean_steps": 50.0,
        "mean_return": 0.1,
        "mean_segregated": 1.0,
        "mean_contacts": 0.0,
        "train_seconds": 10.0 if train != "-" else None,
        "train_frames": 100 if train != "-" else None,
        "eval_seed": 0,
        "outcomes": json.dumps(episodes(n // 2, success=success, **counts)),
        "env_version": "v",
    }


def episodes(n, **counts):
    """``n`` episodes of two learners whose codes agree with the counts."""
    flat = [code for code, k in enumerate(counts.values(), 1) for _ in range(k)]
    return [flat[2 * i : 2 * i + 2] for i in range(n)]


ROWS = [
    row("iql", TEAM, TEAM, "fl-orca", 16, rep=0, collision=2),
    row("iql", TEAM, TEAM, "fl-orca", 12, rep=1, captured=3, timeout=1),
    row("iql", TEAM, TEAM, "goal-orca", 5),
    row("iql", TEAM, SOLO, "fl-orca", 9),
    row("random", "-", TEAM, "fl-orca", 0),
    row("random", "-", SOLO, "fl-orca", 0),
]


def test_pool_adds_learner_episodes_and_each_outcome_column():
    cells = pool(ROWS[:2])
    c = cells[("iql", TEAM, "fl-orca")]
    assert (c.n, c.success, c.collision, c.captured, c.timeout) == (40, 28, 2, 3, 1)
    assert c.lost == 40 - 28 - 2 - 3 - 1
    assert c.rate == 0.7
    assert c.rep_rates == [0.8, 0.6]
    assert c.train_seconds == [10.0, 10.0]


def test_tables_pool_reps_test_against_random_and_split_ad_hoc_and_compositions():
    text = markdown(ROWS)
    main = next(line for line in text.splitlines() if line.startswith("| iql |"))
    cells = [c.strip() for c in main.split("|")[1:-1]]
    assert cells[1].startswith("70 [")  # 28 of 40, the composition row left out
    assert float(cells[2]) < 0.01  # vs random's 0 of 20
    assert cells[4:8] == ["5", "15", "8", "2"]  # collision, lost, captured, timeout %
    assert cells[-1] == "80/60"
    assert "| iql | 5r×2g/k2/one-per-group | 70 | 25 |" in text  # ad hoc
    assert (
        "| iql | 5r×2g/k2/one-per-group | 45 |" in text
    )  # composition: 9 of 20 on the solo team
    assert "Rows: 6; env version(s): v." in text


def test_report_writes_tables_and_figures_and_leaves_the_database_alone(tmp_path):
    pytest.importorskip("matplotlib")
    db = tmp_path / "m.sqlite"
    con = results.connect(db, STUDY.tables)
    for r in ROWS:
        assert MARL_RUNS.insert(con, r)
    con.close()
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    text = report(db, tmp_path / "out", preset="p")
    assert (tmp_path / "out" / "marl-results.md").read_text() == text
    assert (tmp_path / "out" / "marl-success.png").stat().st_size > 1000
    assert (tmp_path / "out" / "marl-adhoc.png").stat().st_size > 1000
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before
    assert report(db, tmp_path / "out", preset="other") == (
        "no MARL results in the database"
    )
    assert len(results.read_rows(db, MARL_RUNS, "p")) == len(ROWS)


def test_report_leaves_invalid_rows_out_and_lists_them(tmp_path):
    pytest.importorskip("matplotlib")
    db = tmp_path / "m.sqlite"
    con = results.connect(db, STUDY.tables)
    for r in ROWS:
        assert MARL_RUNS.insert(con, r)
    con.close()
    with sqlite3.connect(db) as c:  # hand edits: a count too many, an outcome list cut
        c.execute("UPDATE marl_runs SET success = 30 WHERE policy = 'random'")
        c.execute(
            "UPDATE marl_runs SET outcomes = '[[1, 1], [1' "
            "WHERE policy = 'iql' AND teammates = 'goal-orca'"
        )
    text = report(db, tmp_path / "out", preset="p")
    assert "3 invalid row(s) of marl_runs left out" in text
    assert "success 30 > 20 episodes" in text and "outcomes is not JSON" in text
    assert "Rows: 3;" in text  # the tables count only the valid ones
    assert "| random |" not in text
