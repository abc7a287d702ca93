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
    floor_rows = [
        {**suite_row("rule-search", r, k, N, preset="floor-search"), "train_frames": 5}
        for r, k in enumerate(FLOOR_K)
    ]
    # twice the budget on repetitions 0-2: 11, 10, 12 of 20 (the floor: 10 each)
    floor_rows += [
        {
            **suite_row("rule-search", r, k, N, preset="floor-search-x2"),
            "train_frames": 9,
        }
        for r, k in enumerate([11, 10, 12])
    ]
    # the imitation reference on repetitions 0-1: 16 and 17 of 20
    floor_rows += [
        {
            **suite_row("imitation", r, k, N, preset="reference-imitation"),
            "train_frames": 7,
        }
        for r, k in enumerate([16, 17])
    ]
    floor = _db(tmp_path / "floor.sqlite", floor_rows)
    rows = [suite_row("ppo", r, k, N, preset="suite") for r, k in enumerate(PPO_K)]
    rows += [suite_row("ddqn", r, k, N, preset="suite") for r, k in enumerate(DDQN_K)]
    rows += [suite_row("ceiling", r, 19, N, preset="suite") for r in range(10)]
    rows += [suite_row("ceiling_discrete", r, 15, N, preset="suite") for r in range(10)]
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
    assert float(ppo[9]) == pytest.approx(1 / 1024, rel=3e-3)  # 3 digits shown
    assert float(ppo[10]) == pytest.approx(2 / 1024, rel=3e-3)
    assert float(ppo[8]) == 1.0  # P(ppo > floor)
    assert ppo[11] == "**beats the floor**"
    assert table["ddqn"][11] == "below the floor"
    # normalised to the best mean measured, the continuous reference's 95 %:
    # (77.5 - 50) / (95 - 50)
    assert ppo[7] == "+0.61"
    assert table["ddqn"][3] == "10"
    # the imitation reference is shown, never tested against the floor
    assert "imitation" not in table
    # The room above the floor (50 %): the scripted policy's own velocities
    # (95 %) are shown, not counted; the best reference is the imitation
    # (82.5 %: 16 and 17 of 20), above the snapped one (75 %); best known
    # counts PPO too (77.5 %), below it.
    room = markdown_table(page, "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[2] == "50.0 (10)" and paper[4] == "95.0" and paper[5] == "82.5 (2)"
    assert paper[6:] == ["imitation", "82.5", "+32.5", "imitation", "82.5", "yes"]
    others = [r for r in room if r[0] != "paper"]
    assert all(r[2] == "not run yet (0)" for r in others)
    # Twice the budget: repetitions 0-2 at 55 % against the floor's 50 %.
    budget = markdown_table(page, "| task | setup | repetitions | floor mean")
    paper = next(r for r in budget if r[0] == "paper")
    assert paper[2:] == ["3", "50.0", "55.0", "+5.0"]


def test_the_continuous_reference_alone_makes_no_claim_task(dbs, tmp_path):
    floor, _ = dbs
    # PPO at the floor, no snapped reference: only the continuous one is above.
    rows = [suite_row("ppo", r, 10, N, preset="suite") for r in range(10)]
    rows += [suite_row("ceiling", r, 19, N, preset="suite") for r in range(10)]
    db = _db(tmp_path / "flat.sqlite", rows)
    page = confirm_page(floor, db, reference_presets=())
    room = markdown_table(page, "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[4] == "95.0" and paper[-1] == "no" and paper[8] == "+0.0"
    # no claim task: the comparison is exploratory, not adjusted, decides nothing
    (ppo,) = markdown_table(page, "| task | setup | learner |")
    assert ppo[10] == "—" and ppo[11].endswith("(not a claim task: exploratory)")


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


def test_an_ablation_preset_is_its_own_entry_of_the_family(dbs, tmp_path):
    floor, _ = dbs
    rows = [suite_row("ppo", r, 12, N, preset="suite") for r in range(10)]
    rows += [suite_row("ppo", r, 19, N, preset="kickstart-ppo") for r in range(10)]
    db = _db(tmp_path / "both.sqlite", rows)
    page = confirm_page(floor, db)
    table = {r[2]: r for r in markdown_table(page, "| task | setup | learner |")}
    assert set(table) == {"ppo", "ppo (kickstart-ppo)"}
    assert table["ppo"][5] == "60.0" and table["ppo (kickstart-ppo)"][5] == "95.0"
    room = markdown_table(page, "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[9:11] == ["ppo (kickstart-ppo)", "95.0"]


def test_a_learner_far_above_the_floor_does_not_make_its_own_claim_task(dbs, tmp_path):
    floor, _ = dbs
    # PPO at 95 % against the floor's 50 %, but no reference above the floor:
    # the room is the references' alone, 0 points; PPO's row is exploratory.
    rows = [suite_row("ppo", r, 19, N, preset="suite") for r in range(10)]
    db = _db(tmp_path / "ppo.sqlite", rows)
    page = confirm_page(floor, db, reference_presets=())
    room = markdown_table(page, "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[6:9] == ["rule-search", "50.0", "+0.0"]
    assert paper[9:] == ["ppo", "95.0", "no"]
    (ppo,) = markdown_table(page, "| task | setup | learner |")
    assert ppo[10] == "—" and "exploratory" in ppo[11]


def test_the_normalised_score_is_over_the_paired_repetitions(dbs, tmp_path):
    floor, _ = dbs
    # the floor: 50 % in every repetition; a kickstart-ppo learner at 50 % on
    # its 3 repetitions is at the floor: 0, whatever the other repetitions hold
    rows = [suite_row("ppo", r, 10, N, preset="kickstart-ppo") for r in range(3)]
    rows += [suite_row("ceiling", r, 20, N, preset="suite") for r in range(10)]
    db = _db(tmp_path / "k.sqlite", rows)
    (row,) = markdown_table(confirm_page(floor, db), "| task | setup | learner |")
    assert row[2] == "ppo (kickstart-ppo)" and row[7] == "+0.00"


def test_a_gap_of_exactly_the_threshold_is_a_claim_task(tmp_path):
    # 29 and 4 of 100: 25 points, which the float difference puts below 25
    search = suite_row("rule-search", 0, 4, 100, preset="floor-search")
    snapped = suite_row("ceiling_discrete", 0, 29, 100, preset="reference-snapped")
    floor = _db(tmp_path / "f.sqlite", [{**search, "train_frames": 5}, snapped])
    db = _db(tmp_path / "s.sqlite", [])
    room = markdown_table(confirm_page(floor, db), "| task | setup | floor mean")
    paper = next(r for r in room if r[0] == "paper")
    assert paper[8] == "+25.0" and paper[-1] == "yes"


def test_a_retest_is_exploratory_and_learners_come_from_several_databases(
    dbs, tmp_path
):
    floor, suite = dbs
    retest = [
        suite_row("ppo", r, 19, N, preset="kickstart-ppo@greedy") for r in range(10)
    ]
    other = _db(tmp_path / "other.sqlite", retest)
    one = confirm_page(floor, suite)
    both = confirm_page(floor, [suite, other])
    table = {r[2]: r for r in markdown_table(both, "| task | setup | learner |")}
    # read from the second database; never in the family however well it does
    greedy = table["ppo (kickstart-ppo@greedy)"]
    assert greedy[10] == "—" and greedy[11] == "not shown (a re-test: exploratory)"
    # the family is as it was: PPO's Holm p over the same two comparisons
    base = {r[2]: r for r in markdown_table(one, "| task | setup | learner |")}
    assert table["ppo"][10] == base["ppo"][10]
    assert "the 2 comparisons on claim tasks" in both
