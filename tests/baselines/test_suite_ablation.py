"""An ablation preset against its base: paired by repetition, hand-checked numbers."""

from __future__ import annotations

import itertools

import pytest

from baselines.engine.results import connect
from baselines.studies.suite import ablation as suite_ablation
from baselines.studies.suite.study import SUITE_RUNS
from tests.baselines.suite_rows import insert, suite_row

N = 20  # test episodes per repetition
BASE = [10, 12, 8, 15, 11, 9, 14, 10, 13, 12]  # base PPO successes, reps 0..9
# The variant wins every repetition but r3 (a loss of 1) and r5 (a tie).
VARIANT = [14, 16, 11, 14, 15, 9, 18, 15, 17, 16]


def _insert(con, preset, policy, rep, k, task="paper"):
    insert(con, suite_row(policy, rep, k, N, preset=preset, task=task))


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "suite.sqlite"
    con = connect(path, [SUITE_RUNS])
    for rep in range(10):
        _insert(con, "base", "ppo", rep, BASE[rep])
        _insert(con, "base", "goal", rep, 11)  # a heuristic: not ablated
        _insert(con, "base@greedy", "ppo", rep, VARIANT[rep])
        _insert(con, "base", "ddqn", rep, 7 + rep % 3)  # a re-test copies it:
        _insert(con, "base@greedy", "ddqn", rep, 7 + rep % 3)  # not compared
        _insert(con, "base@greedy", "ppo", rep, 5, task="no-goal")  # no base line
    _insert(con, "base", "ppo", 0, 3, task="unassisted")  # not in the variant
    _insert(con, "base", "ppo", 10, 20)  # a base repetition the variant lacks
    con.commit()
    con.close()
    return path


def _signed_rank_two_sided(d):
    """Brute force: enumerate every sign flip of the non-zero |d|'s mean ranks."""
    d = [x for x in d if x != 0]
    a = sorted(abs(x) for x in d)
    rank = {v: sum(i + 1 for i, w in enumerate(a) if w == v) / a.count(v) for v in a}
    w_obs = sum(rank[abs(x)] for x in d if x > 0)
    total = sum(rank[abs(x)] for x in d)
    ws = [
        sum(rank[abs(x)] for x, s in zip(d, signs, strict=True) if s)
        for signs in itertools.product([0, 1], repeat=len(d))
    ]
    dev = abs(w_obs - total / 2)
    return sum(abs(w - total / 2) >= dev - 1e-12 for w in ws) / len(ws)


def test_only_shared_learner_lines_are_paired_by_repetition(db):
    found = suite_ablation.ablations(db, "base", "base@greedy")
    assert [(a.variant.task, a.variant.policy) for a in found] == [("paper", "ppo")]
    (a,) = found
    assert a.repetitions == tuple(range(10))  # base repetition 10 left out
    assert a.base.mean == pytest.approx(sum(BASE) / 10 / N)
    d = [(v - b) / N for v, b in zip(VARIANT, BASE, strict=True)]
    assert a.p == pytest.approx(_signed_rank_two_sided(d))
    assert a.holm_p == pytest.approx(a.p)  # a family of one
    # P(variant > base) over all 10 x 10 pairs, ties counting one half.
    pairs = [(v > b) + 0.5 * (v == b) for v in VARIANT for b in BASE]
    assert a.poi == pytest.approx(sum(pairs) / 100)


def test_the_page_states_each_repetitions_pair(db, tmp_path):
    out = tmp_path / "abl.md"
    text = suite_ablation.report_ablation(db, "base", "base@greedy", out)
    assert out.read_text() == text
    assert "r3 0.750 → 0.700" in text and "r5 0.450 → 0.450" in text
    assert "Preliminary" not in text  # 10 repetitions: 2/1024 is attainable
    row = next(ln for ln in text.splitlines() if ln.startswith("| paper"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # repetitions, wins (8 ahead, 1 tie), base and variant mean
    assert cells[4:8] == ["10", "8.5", "57.0", "72.5"]
    assert "pairs with" in suite_ablation.report_ablation(db, "base@greedy", "nothing")


def test_too_few_repetitions_are_marked_preliminary(db):
    con = connect(db, [SUITE_RUNS])
    for rep in range(3):
        _insert(con, "base@sample", "ppo", rep, BASE[rep] + 1)
    con.commit()
    con.close()
    (a,) = suite_ablation.ablations(db, "base", "base@sample")
    assert a.repetitions == (0, 1, 2) and a.wins == 3
    assert a.p == pytest.approx(0.25)  # 2 / 2^3, the smallest two-sided p
    page = suite_ablation.ablation_page("base", "base@sample", [a])
    assert "**Preliminary**: with 3 paired repetitions" in page


def test_an_ablation_page_says_where_each_side_trained(db):
    pytest.importorskip("torch")
    from baselines.learners.nets import save_checkpoint

    folder = db.parent / "checkpoints"
    folder.mkdir()
    intel = {"cpu": "Intel Xeon", "cpu_capability": "AVX512", "torch": "2.13.0"}
    amd = {"cpu": "AMD EPYC", "cpu_capability": "AVX2", "torch": "2.13.0"}
    records = [{"machine": amd}, {"reproduced_on": intel}, {}]  # base reps 0-2
    con = connect(db, [SUITE_RUNS])
    con.execute("delete from suite_runs where policy = 'ppo' and task = 'paper'")
    for rep in range(4):
        for preset, k, record in (
            ("base", BASE[rep], records[rep] if rep < 3 else None),
            ("abl", VARIANT[rep], {"machine": intel}),
        ):
            row = suite_row("ppo", rep, k, N, preset=preset)
            row["checkpoint"] = f"checkpoints/{preset}-r{rep}.pt"
            if record is not None:  # base repetition 3's file is missing
                save_checkpoint(
                    {"format": "segswarm-test-v1", "config": {}, "state_dict": {},
                     **record},
                    folder / f"{preset}-r{rep}.pt",
                )  # fmt: skip
            insert(con, row)
    con.commit()
    con.close()
    found = suite_ablation.ablations(db, "base", "abl")
    assert suite_ablation.training_machines(db, "base", found) == {
        "AMD EPYC, AVX2, 2.13.0": 1,
        "checkpoint not there": 1,
        "not recorded": 1,
        "reproduced on Intel Xeon, AVX512, 2.13.0": 1,
    }
    assert suite_ablation.training_machines(db, "abl", found) == {
        "Intel Xeon, AVX512, 2.13.0": 4
    }
    text = suite_ablation.report_ablation(db, "base", "abl")
    assert "`abl`: Intel Xeon, AVX512, 2.13.0 (4)" in text
    assert "`base`: AMD EPYC, AVX2, 2.13.0 (1), checkpoint not there (1)" in text
    # a learner row without a file, and a machine record missing a key
    con = connect(db, [SUITE_RUNS])
    con.execute("update suite_runs set checkpoint = NULL where preset = 'abl'")
    con.commit()
    con.close()
    assert suite_ablation.training_machines(db, "abl", found) == {"no checkpoint": 4}
    save_checkpoint(
        {"format": "segswarm-test-v1", "config": {}, "state_dict": {},
         "machine": {"cpu": "Arm"}},
        folder / "base-r0.pt",
    )  # fmt: skip
    assert "Arm, ?, ?" in suite_ablation.training_machines(db, "base", found)
    # only the repetitions both sides have count
    con = connect(db, [SUITE_RUNS])
    con.execute("delete from suite_runs where preset = 'abl' and repetition = 0")
    con.commit()
    con.close()
    found = suite_ablation.ablations(db, "base", "abl")
    assert "Arm, ?, ?" not in suite_ablation.training_machines(db, "base", found)
    # a re-test tests the base's own learners: no machines to compare
    assert "Trained on" not in suite_ablation.report_ablation(db, "base", "base@greedy")


def test_a_machine_record_in_words_tolerates_a_missing_key():
    from baselines.learners.training import machine, machine_label

    here = machine()
    assert machine_label(here) == (
        f"{here['cpu']}, {here['cpu_capability']}, {here['torch']}"
    )
    assert machine_label({"cpu": "Arm"}) == "Arm, ?, ?"
    assert machine_label(None) == machine_label({}) == "not recorded"


def test_a_retest_changes_the_learner_its_mode_retests():
    from baselines.studies.suite.cli import RETEST_MODES
    from baselines.studies.suite.retest import MODES, retested_of

    assert sorted(MODES) == sorted(RETEST_MODES)  # the parser's choices
    assert suite_ablation.changed_learners("suite@greedy") == ("ppo",)
    assert suite_ablation.changed_learners("suite-maps@epsilon") == ("ddqn",)
    with pytest.raises(ValueError, match="not a re-test's preset"):
        retested_of("suite@nope")
