"""The confirmatory page: learners against the searched floor, by repetition."""

from __future__ import annotations

import pytest

from baselines.engine.results import connect
from baselines.studies.suite.confirm import confirm_page, pairings
from baselines.studies.suite.study import SUITE_RUNS
from tests.baselines.suite_rows import insert, markdown_table, suite_row

N = 20  # episodes per row
FLOOR_K = [10] * 10  # the floor: 50 % in every repetition
PPO_K = [14, 15, 16, 12, 18, 13, 17, 11, 19, 20]  # above it in every repetition
DDQN_K = [4, 5, 6, 7, 8, 9, 3, 2, 1, 11]  # below it in 9 of 10


def _db(path, rows):
    con = connect(path, [SUITE_RUNS])
    for row in rows:
        insert(con, row)
    con.commit()
    con.close()
    return path


@pytest.fixture
def dbs(tmp_path):
    floor = _db(
        tmp_path / "floor.sqlite",
        [
            {
                **suite_row("rule-search", r, k, N, preset="floor-search"),
                "train_frames": 5,
            }
            for r, k in enumerate(FLOOR_K)
        ],
    )
    rows = [suite_row("ppo", r, k, N, preset="suite") for r, k in enumerate(PPO_K)]
    rows += [suite_row("ddqn", r, k, N, preset="suite") for r, k in enumerate(DDQN_K)]
    rows += [suite_row("ceiling", r, 19, N, preset="suite") for r in range(10)]
    return floor, _db(tmp_path / "suite.sqlite", rows)


def test_the_family_is_tested_by_repetition_and_holm_adjusted(dbs):
    page = confirm_page(*dbs)
    table = {
        r[2]: r
        for r in markdown_table(page, "| task | setup | learner |")
        if r[0] == "paper"
    }
    # PPO wins in all 10 pairs: p = 1/2^10; Holm over the family of two.
    ppo = table["ppo"]
    assert float(ppo[8]) == pytest.approx(1 / 1024, rel=3e-3)  # 3 digits shown
    assert float(ppo[9]) == pytest.approx(2 / 1024, rel=3e-3)
    assert float(ppo[7]) == 1.0  # P(ppo > floor)
    assert ppo[10] == "**beats the floor**"
    assert table["ddqn"][10] == "below the floor"
    assert table["ddqn"][3] == "10"
    # The room above the floor: the reference at 95 %, the floor at 50 %.
    room = markdown_table(page, "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[2] == "50.0 (10)" and paper[4] == "ceiling" and paper[7] == "yes"
    assert paper[6] == "+45.0"
    others = [r for r in room if r[0] != "paper"]
    assert all(r[2] == "not run yet (0)" for r in others)


def test_pairs_need_the_same_episodes(dbs, tmp_path):
    floor_rows = [
        suite_row("rule-search", 0, 10, N, preset="floor-search"),
    ]
    moved = {**suite_row("ppo", 0, 12, N, preset="suite"), "eval_seed": 99}
    with pytest.raises(ValueError, match="not the floor's"):
        pairings(floor_rows, [moved], [("paper", "10x3")])
    # A repetition the floor has not run yet is left out, not paired.
    late = suite_row("ppo", 5, 12, N, preset="suite")
    (pr,) = pairings(floor_rows, [late], [("paper", "10x3")])
    assert pr.repetitions == ()
