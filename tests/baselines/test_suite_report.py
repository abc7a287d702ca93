"""The suite's results pages: every number regenerated from a stored database."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from baselines.engine.results import connect
from baselines.studies.suite import report as suite_report
from baselines.studies.suite.study import SUITE_RUNS
from tests.baselines.suite_rows import insert, markdown_table, suite_row

EPISODES = 20
# Successes out of EPISODES per repetition (10 repetitions), paper 10x3.
SUCCESSES = {
    "random": [0, 0, 1, 0, 0, 0, 0, 0, 0, 0],
    "goal": [12, 9, 14, 10, 13, 8, 12, 11, 13, 9],
    "follow": [3, 4, 2, 3, 5, 3, 4, 2, 3, 3],
    "follow-goal": [3, 3, 3, 4, 2, 3, 4, 3, 2, 3],
    "keeper": [4, 3, 3, 4, 4, 3, 2, 5, 3, 4],
    "ceiling": [20, 20, 19, 20, 20, 20, 20, 19, 20, 20],
    "ddqn": [14, 6, 15, 12, 16, 9, 13, 11, 17, 7],
}


def _row(policy, rep, k, n=EPISODES):
    return suite_row(policy, rep, k, n)


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "suite.sqlite"
    con = connect(path, [SUITE_RUNS])
    for policy, ks in SUCCESSES.items():
        for rep, k in enumerate(ks):
            insert(con, _row(policy, rep, k))
    con.commit()
    con.close()
    return path


def _iqm(x):
    x = sorted(x)
    cut = len(x) // 4
    return float(np.mean(x[cut : len(x) - cut]))


def _boot_ci(x, reps=2000, seed=0):
    # The definition, one resample at a time: draw n repetitions with replacement.
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(x), size=(reps, len(x), 1))
    vals = [_iqm([x[i] for i in idx[b, :, 0]]) for b in range(reps)]
    return np.percentile(vals, [2.5, 97.5])


def _poi(x, y):
    return np.mean([1.0 if a > b else 0.5 if a == b else 0.0 for a in x for b in y])


def _signed_rank(d):
    d = [v for v in d if v != 0]
    absd = np.abs(d)
    ranks = [
        np.mean([1 + k for k, w in enumerate(sorted(absd)) if w == v]) for v in absd
    ]
    obs = sum(r for r, v in zip(ranks, d, strict=True) if v > 0)
    ts = [
        sum(r for r, s in zip(ranks, signs, strict=True) if s)
        for signs in itertools.product((0, 1), repeat=len(d))
    ]
    return float(np.mean(np.array(ts) >= obs - 1e-9))


def _holm(ps):
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    out, running = [0.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        out[i] = running
    return out


def _pval(text):
    return float(text.replace("*", "").strip())


def test_the_page_regenerates_every_number_from_the_database(db, tmp_path):
    out = tmp_path / "pages"
    index = suite_report.report(db, out)
    page = (out / "paper.md").read_text()
    assert (out / "paper-iqm.png").stat().st_size > 0
    assert (out / "paper-profiles.png").stat().st_size > 0
    rates = {p: [k / EPISODES for k in ks] for p, ks in SUCCESSES.items()}
    means = {p: float(np.mean(v)) for p, v in rates.items()}
    heur = ["random", "goal", "follow", "follow-goal", "keeper"]
    floor = max(heur, key=lambda h: means[h])
    assert floor == "goal"

    rows = markdown_table(page, "| policy | role")
    assert [r[0] for r in rows] == [*heur, "ceiling", "ddqn"]
    for r in rows:
        p = r[0]
        role = {"goal": "floor", "ceiling": "ceiling", "ddqn": "learner"}.get(
            p, "heuristic"
        )
        assert r[1] == role
        assert int(r[2]) == 10 and int(r[3]) == EPISODES
        assert float(r[4]) == pytest.approx(100 * means[p], abs=0.05)
        iqm_txt, ci_txt = r[5].split(" [")
        assert float(iqm_txt) == pytest.approx(100 * _iqm(rates[p]), abs=0.05)
        lo, hi = (float(v) for v in ci_txt.rstrip("]").split(", "))
        want = 100 * _boot_ci(rates[p])
        assert (lo, hi) == pytest.approx(tuple(want), abs=0.05)
        if p == "ddqn":
            norm = (means[p] - means[floor]) / (means["ceiling"] - means[floor])
            assert float(r[6]) == pytest.approx(norm, abs=0.005)
        else:
            assert r[6] == "—"

    comps = markdown_table(page, "| learner | vs")
    assert [c[1].replace(" (floor)", "") for c in comps] == heur
    assert comps[1][1] == "goal (floor)"
    # On integer success counts (same episodes per repetition): exact ties.
    ps = [_signed_rank(np.subtract(SUCCESSES["ddqn"], SUCCESSES[h])) for h in heur]
    adjusted = _holm(ps)
    for c, h, p, a in zip(comps, heur, ps, adjusted, strict=True):
        assert c[0] == "ddqn" and int(c[2]) == 10
        poi_txt, poi_ci = c[3].split(" [")
        assert float(poi_txt) == pytest.approx(_poi(rates["ddqn"], rates[h]), abs=6e-4)
        lo, hi = (float(v) for v in poi_ci.rstrip("]").split(", "))
        assert 0 <= lo <= float(poi_txt) <= hi <= 1
        assert _pval(c[4]) == pytest.approx(p, rel=5e-3, abs=5e-5)
        assert _pval(c[5]) == pytest.approx(a, rel=5e-3, abs=5e-5)
        assert c[5].endswith("*") == (a <= 0.01)
    # The learner beats random, follow, follow-goal and keeper after Holm; not goal.
    assert [c[5].endswith("*") for c in comps] == [True, False, True, True, True]

    idx = markdown_table(index, "| task | setup")
    assert len(idx) == 1
    r = idx[0]
    assert r[:3] == ["[paper](paper.md)", "10r×3g", "test"]
    assert r[3] == f"{100 * means['goal']:.1f} (goal)"
    assert float(r[4]) == pytest.approx(100 * means["ceiling"], abs=0.05)
    assert r[5:7] == ["ddqn", "10"]
    iqm_txt, ci_txt = r[7].split(" [")
    assert float(iqm_txt) == pytest.approx(100 * _iqm(rates["ddqn"]), abs=0.05)
    want = 100 * _boot_ci(rates["ddqn"])
    lo, hi = (float(v) for v in ci_txt.rstrip("]").split(", "))
    assert (lo, hi) == pytest.approx(tuple(want), abs=0.05)
    norm = (means["ddqn"] - means["goal"]) / (means["ceiling"] - means["goal"])
    assert float(r[8]) == pytest.approx(norm, abs=0.005)
    assert float(r[9]) == pytest.approx(_poi(rates["ddqn"], rates["goal"]), abs=6e-4)
    assert float(r[10].replace("*", "")) == pytest.approx(
        adjusted[1], rel=5e-3, abs=5e-5
    )
    assert "Repetitions (trainings, the unit of every statistic): 10." in page


def test_few_repetitions_are_said_to_be_unable_to_reach_significance(tmp_path):
    path = tmp_path / "few.sqlite"
    con = connect(path, [SUITE_RUNS])
    for policy in ("goal", "ddqn"):
        for rep in range(3):
            insert(con, _row(policy, rep, 20 if policy == "ddqn" else 0))
    con.commit()
    con.close()
    suite_report.report(path, tmp_path / "out")
    page = (tmp_path / "out" / "paper.md").read_text()
    assert (
        "smallest attainable p is 0.125, so no comparison can reach p <= 0.01" in page
    )
    comps = markdown_table(page, "| learner | vs")
    assert _pval(comps[0][4]) == pytest.approx(0.125)
    assert not comps[0][5].endswith("*")


def test_an_empty_database_has_no_pages(tmp_path):
    assert suite_report.report(tmp_path / "none.sqlite", tmp_path) == (
        "no results in the database"
    )


def test_the_suite_command_line_writes_the_same_pages(db, tmp_path, capsys):
    from baselines.cli import main

    a, b = tmp_path / "a", tmp_path / "b"
    suite_report.report(db, a)
    assert main(["report", "--db", str(db), "--out", str(b)]) == 0
    assert "| [paper](paper.md) | 10r×3g | test |" in capsys.readouterr().out
    for name in ("index.md", "paper.md"):
        assert (a / name).read_text() == (b / name).read_text()


def _ends_page(tmp_path, name, rows):
    path = tmp_path / f"{name}.sqlite"
    con = connect(path, [SUITE_RUNS])
    for row in rows:
        insert(con, row)
    con.commit()
    con.close()
    suite_report.report(path, tmp_path / name)
    return (tmp_path / name / "paper.md").read_text()


def test_the_page_says_how_each_policys_episodes_ended(tmp_path):
    # Two repetitions of 10 episodes: goal wins 3 + 5 and crashes the rest;
    # ddqn wins 6 + 4, loses its group twice and hits a wall once in rep 0,
    # and times out twice in rep 1 (the rest collisions).
    walls = {**suite_row("ddqn", 0, 6, 10), "collision": 1, "lost": 2, "obstacle": 1}
    walls["outcomes"] = "[1, 1, 1, 1, 1, 1, 2, 3, 3, 6]"
    late = {**suite_row("ddqn", 1, 4, 10), "collision": 4, "timeout": 2}
    late["outcomes"] = "[1, 1, 1, 1, 2, 2, 2, 2, 5, 5]"
    goal = [suite_row("goal", 0, 3, 10), suite_row("goal", 1, 5, 10)]
    page = _ends_page(tmp_path, "walls", [*goal, walls, late])
    header = (
        "| policy | episodes | success % | collision % | lost % | captured % "
        "| timeout % | obstacle % |"
    )
    assert header in page.splitlines()
    # of 20 episodes each: goal 8 won, 12 collisions; ddqn 10 won, 5 collisions,
    # 2 lost, 2 timeouts, 1 obstacle
    assert markdown_table(page, "| policy | episodes |") == [
        ["goal", "20", "40.0", "60.0", "0.0", "0.0", "0.0", "0.0"],
        ["ddqn", "20", "50.0", "25.0", "10.0", "0.0", "10.0", "5.0"],
    ]
    assert "each policy's episodes of the 2 repetition(s) every policy" in page
    # Where no policy hit an obstacle (a task without a map), no such column.
    page = _ends_page(tmp_path, "open", [*goal, late])
    assert header.removesuffix(" obstacle % |") in page.splitlines()
    assert "obstacle %" not in page
    # A policy with a repetition the others lack yet: only the shared one is
    # pooled, for every policy (goal's rep 0: 3 won, 7 collisions; ddqn's: 6, 1,
    # 2 lost, 1 obstacle); a row written before the obstacle column counts 0.
    older = {k: v for k, v in suite_row("follow", 0, 5, 10).items() if k != "obstacle"}
    assert "obstacle" not in older
    page = _ends_page(tmp_path, "partial", [*goal, walls, older])
    assert "of the 1 repetition(s) every policy" in page
    assert markdown_table(page, "| policy | episodes |") == [
        ["goal", "10", "30.0", "70.0", "0.0", "0.0", "0.0", "0.0"],
        ["follow", "10", "50.0", "50.0", "0.0", "0.0", "0.0", "0.0"],
        ["ddqn", "10", "60.0", "10.0", "20.0", "0.0", "0.0", "10.0"],
    ]
