"""Training curves of kept learners: hand-made curves, hand-worked summaries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.engine.results import connect
from baselines.learners.nets import MARL_FORMAT, save_checkpoint
from baselines.learners.training import machine
from baselines.studies.suite import curves as suite_curves
from tests.baselines.suite_rows import insert, suite_row
from tests.baselines.tiny_ppo import tiny_ppo

N = 20
# PPO repetition 0 rises and stays; repetition 1 rises, then collapses.
STEPS = [1000 * (i + 1) for i in range(20)]
RISE = [0.1 * min(i, 8) for i in range(20)]  # 0.0, 0.1, ..., 0.8, then 0.8
COLLAPSE = [0.1 * i for i in range(10)] + [0.1] * 10  # peaks at 0.9, ends 0.1


def _ckpt(curves):
    return {"format": MARL_FORMAT, "n_actions": 9, "curves": curves}


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "suite.sqlite"
    con = connect(path, [suite_curves.SUITE_RUNS])
    (tmp_path / "checkpoints").mkdir()
    for rep, (success, curve, entropy) in enumerate(
        [(16, RISE, 1.5), (2, COLLAPSE, 0.2), (5, None, None)]
    ):
        row = suite_row("ppo", rep, success, N)
        row["checkpoint"] = f"checkpoints/ppo-r{rep}.pt"
        insert(con, row)
        curves = {}
        if curve is not None:
            curves = {
                "train/success_rate": [STEPS, curve],
                "train/entropy": [STEPS, [entropy] * 20],
            }
        save_checkpoint(_ckpt(curves), tmp_path / row["checkpoint"])
    insert(con, suite_row("goal", 0, 9, N))  # not a learner: no curve
    con.commit()
    con.close()
    return path


def test_trailing_mean_late_mean_and_peak_by_hand():
    np.testing.assert_allclose(
        suite_curves.trailing_mean([1, 2, 3, 4, 5, 6], window=3),
        [1, 1.5, 2, 3, 4, 5],
    )
    assert suite_curves.late_mean(list(range(20))) == 18.5  # the last 2 of 20
    assert suite_curves.late_mean([3.0]) == 3.0
    # COLLAPSE: the trailing mean of 5 is highest at points 5..9 (0.5..0.9).
    top, at = suite_curves.peak(STEPS, COLLAPSE)
    assert top == pytest.approx(0.7) and at == 10_000
    # Only whole windows count: a lucky first batch (1.0) is not the peak;
    # the window of points 5..9 (all 0.5) is.
    lucky = [1.0, 0, 0, 0, 0, 0.5, 0.5, 0.5, 0.5, 0.5]
    assert suite_curves.peak(STEPS[:10], lucky) == (0.5, 10_000)
    # shorter than a window: the whole curve is the one window
    assert suite_curves.peak([1, 2, 3], [0.2, 0.6, 0.1]) == (pytest.approx(0.3), 3)


def test_the_page_gives_each_repetitions_curve_summary(db, tmp_path):
    page = suite_curves.report_curves(db, "hand", tmp_path / "out")
    assert page == (tmp_path / "out" / "hand.md").read_text()
    assert "## paper 10r×3g, ppo" in page
    assert "repetitions 2." in page  # kept without a curve
    assert f"entropy at end (max {math.log(9):.2f})" in page
    rows = [ln for ln in page.splitlines() if ln.startswith(("| 0 ", "| 1 "))]
    # rep 0: test 16/20; the last 2 points 0.8; peak: trailing mean 0.8 first at
    # point 8 + 4 = 12 (points 8..12 all 0.8), frame 13,000; entropy 1.5.
    assert rows[0] == "| 0 | 80.0 | 80.0 | 80.0 | 13,000 | 1.500 |"
    assert rows[1] == "| 1 | 10.0 | 10.0 | 70.0 | 10,000 | 0.200 |"
    assert (tmp_path / "out" / "paper-10x3-ppo-curves.png").stat().st_size > 0
    assert "goal" not in page


def test_a_preset_without_learner_rows_is_refused(db, tmp_path):
    con = connect(db, [suite_curves.SUITE_RUNS])
    insert(con, suite_row("goal", 0, 9, N, preset="floors-only"))
    con.commit()
    con.close()
    with pytest.raises(ValueError, match="no valid learner rows of preset 'floors-"):
        suite_curves.runs_of(db, "floors-only")


def test_a_missing_checkpoint_is_named_on_the_page(db, tmp_path):
    (tmp_path / "checkpoints" / "ppo-r1.pt").unlink()
    page = suite_curves.curves_page("hand", suite_curves.runs_of(db, "hand"))
    assert "Checkpoint missing: repetitions 1." in page
    assert "| 1 |" not in page and "| 0 | 80.0 |" in page
    assert "\n\n\n" not in page


def test_backfill_stores_a_curve_only_where_training_again_gives_the_weights(
    tmp_path, capsys
):
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from baselines.learners.nets import load_checkpoint
    from baselines.learners.ppo import train

    cfg = tiny_ppo(algo="ippo", team="5x2/k1/random", total_frames=400, seed=7)
    ckpt = train(cfg)
    curves = ckpt.pop("curves")  # kept as before curves were stored
    (tmp_path / "checkpoints").mkdir()
    altered = {**ckpt, "state_dict": dict(ckpt["state_dict"])}
    first = next(iter(altered["state_dict"]))
    altered["state_dict"][first] = altered["state_dict"][first] + 1e-6
    save_checkpoint(ckpt, tmp_path / "checkpoints" / "same.pt")
    save_checkpoint(altered, tmp_path / "checkpoints" / "other.pt")
    db = tmp_path / "suite.sqlite"
    con = connect(db, [suite_curves.SUITE_RUNS])
    for rep, name in enumerate(("same", "other")):
        row = suite_row("ppo", rep, 5, N, setup="5x2")
        row["checkpoint"] = f"checkpoints/{name}.pt"
        insert(con, row)
    con.commit()
    con.close()
    done = suite_curves.backfill(db, "hand", progress=False)
    assert done == {"checkpoints/other.pt": False, "checkpoints/same.pt": True}
    same = load_checkpoint(tmp_path / "checkpoints" / "same.pt")
    assert same["curves"] == curves and same["reproduced_on"] == machine()
    other = load_checkpoint(tmp_path / "checkpoints" / "other.pt")
    assert "curves" not in other and "reproduced_on" not in other
    # the page has the stored curve and names the other as kept without one
    page = suite_curves.curves_page("hand", suite_curves.runs_of(db, "hand"))
    assert "repetitions 1." in page and "| 0 | 25.0 |" in page
    # a second backfill retrains only the one still without a curve, and says
    # on which machines the two trainings ran
    assert suite_curves.backfill(db, "hand") == {"checkpoints/other.pt": False}
    said = capsys.readouterr().out
    here = machine()
    assert said.startswith("checkpoints/other.pt: trained again, weights differ")
    trained = f"{here['cpu']}, {here['cpu_capability']}, {here['torch']}"
    assert f"trained on: {trained}; here: {trained})" in said
    assert torch.equal(
        load_checkpoint(tmp_path / "checkpoints" / "same.pt")["state_dict"][first],
        ckpt["state_dict"][first],
    )
