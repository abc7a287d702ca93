"""The single-learner tables from known rows; the report from a database."""

import hashlib
import json
import re

import pytest

from baselines.engine import results
from baselines.studies.paper.report import (
    aggregate,
    markdown_tables,
    report,
    statistics_note,
)
from baselines.studies.paper.study import RUNS, STUDY


def row(train, test, policy, success, episodes=50, rep=0, sensing="local", **fails):
    counts = {k: fails.get(k, 0) for k in ("collision", "lost", "captured", "timeout")}
    counts["lost"] += episodes - success - sum(counts.values())
    return {
        "preset": "p",
        "train_setup": train,
        "test_setup": test,
        "sensing": sensing,
        "policy": policy,
        "repetition": rep,
        "episodes": episodes,
        "success": success,
        **counts,
        "mean_steps": 70.0,
        "mean_return": 0.0,
        "mean_segregated": 1.0,
        "explored_states": 100 if policy == "ddqn" else None,
        "train_fps": 400.0 if policy == "ddqn" else None,
        "eval_seed": 0,
        "outcomes": json.dumps(codes(success=success, **counts)),
        "train_frames": 1000 if policy == "ddqn" else None,
        "env_version": "v1",
    }


def codes(**counts):
    """An outcome list that agrees with the counts (codes in column order)."""
    return [code for code, k in enumerate(counts.values(), 1) for _ in range(k)]


ROWS = [
    row("5x2", "5x2", "ddqn", 40, rep=0),
    row("5x2", "5x2", "ddqn", 44, rep=1),
    row("5x1", "5x2", "ddqn", 10, rep=0),
    row("5x1", "5x2", "ddqn", 12, rep=1),
    row("-", "5x2", "goal", 41, rep=0),
]


def test_aggregate_pools_repetitions_and_tables_flag_significance():
    cells = aggregate(ROWS)
    fixed = cells[("5x2", "5x2", "local", "ddqn")]
    assert (fixed.success, fixed.episodes) == (84, 100)
    assert fixed.kind == "fixed" and fixed.label == "ddqn@5r×2g"
    assert cells[("5x1", "5x2", "local", "ddqn")].kind == "extrapolation"
    assert cells[("-", "5x2", "local", "goal")].kind == "heuristic"
    text = markdown_tables(cells)
    assert "| 5r×1g -> 5r×2g | 84 [" in text
    # 84 % vs 22 % pooled, but 2 repetitions: the exact two-sided signed-rank
    # test over repetitions gives p = 2 / 2^2 = 0.5, not an episode-level p.
    assert "| 0.500 | no significant difference |" in text
    assert "Fixed better" not in text


def test_significance_comes_from_repetitions_paired_on_their_episodes():
    # 8 repetitions, Fixed ahead in each: two-sided p = 2 / 2^8 = 0.0078 <= 0.01.
    rows = [row("5x2", "5x2", "ddqn", 40 + r, rep=r) for r in range(8)]
    rows += [row("5x1", "5x2", "ddqn", 30 - r, rep=r) for r in range(8)]
    cells = aggregate(rows)
    text = markdown_tables(cells)
    assert "| 0.008 * | Fixed better |" in text
    # One repetition reversed: enumerated p = 2 * P(T+ >= 35 of 36) = 4 / 256.
    rows[0] = row("5x2", "5x2", "ddqn", 25, rep=0)  # the smallest |d|
    text = markdown_tables(aggregate(rows))
    assert "| 0.016 | no significant difference |" in text
    three = [row("5x2", "5x2", "ddqn", 40, rep=r) for r in range(3)]
    assert "smallest attainable p is 0.25" in statistics_note(aggregate(three))
    assert "smallest attainable" not in statistics_note(cells)


def test_each_failure_cause_is_pooled_in_its_own_column():
    rows = [
        row("5x1", "5x1", "ddqn", 10, episodes=20, collision=1, captured=2, timeout=3),
        row("5x1", "5x1", "ddqn", 10, episodes=20, rep=1, collision=1, timeout=1),
    ]
    c = aggregate(rows)[("5x1", "5x1", "local", "ddqn")]
    # Rows without an obstacle count (as older rows) pool 0 there.
    assert c.counts == {
        "collision": 2,
        "lost": 12,
        "captured": 2,
        "timeout": 4,
        "obstacle": 0,
    }
    assert c.failure_rate("collision") == 2 / 40
    assert c.failure_rate("lost") == 12 / 40
    assert c.failure_rate("captured") == c.failure_rate("collision")
    assert c.failure_rate("timeout") == 4 / 40
    line = next(
        s for s in markdown_tables(aggregate(rows)).splitlines() if "| fixed |" in s
    )
    assert "| 5 | 30 | 5 | 10 |" in line  # collision, lost, captured, timeout %


def test_report_warns_when_rows_come_from_several_env_versions(tmp_path):
    pytest.importorskip("matplotlib")
    db = tmp_path / "r.sqlite"
    con = results.connect(db, STUDY.tables)
    for r in [*ROWS, {**row("5x1", "5x1", "ddqn", 45), "env_version": "v2"}]:
        assert RUNS.insert(con, r)
    con.close()
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    text = report(db, tmp_path / "out", preset="p")
    assert "2 versions of the env (v1, v2)" in text
    assert "Training throughput: 400 frames/s" in text
    assert (tmp_path / "out" / "results.md").read_text() == text
    assert (tmp_path / "out" / "failures.png").stat().st_size > 1000
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before
    assert report(db, tmp_path / "none", preset="q") == "no results in the database"


def test_the_stored_paper_small_page_is_what_its_database_gives():
    # docs/results/paper-small: every table of results.md regenerated from the
    # stored rows (the relabelled, repetition-level page), number for number.
    from pathlib import Path

    from baselines.engine.results import read_rows, split_rows

    folder = Path(__file__).parents[2] / "docs" / "results" / "paper-small"
    rows, bad = split_rows(RUNS, read_rows(folder / "segswarm.sqlite", RUNS))
    assert rows and not bad
    cells = aggregate(rows)
    want = statistics_note(cells) + "\n" + markdown_tables(cells)
    page = (folder / "results.md").read_text()
    assert want in page
    # No p-value on the page carries a star (3 repetitions cannot reach 0.01).
    assert not re.search(r"[0-9] \*", page)
