"""The stored task-suite pages are what their stored database gives."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from baselines.results import read_rows, split_rows
from baselines.suite_report import cells_of, index_page, task_page
from baselines.suite_study import SUITE_RUNS

FOLDER = Path(__file__).parents[2] / "docs" / "results" / "suite-v1"
#: Each stored preset's pages folder.
PAGES = {"suite": "pages", "suite-adhoc": "pages-adhoc"}


@pytest.mark.parametrize("preset", sorted(PAGES))
def test_every_stored_page_is_regenerated_number_for_number(preset):
    rows, bad = split_rows(
        SUITE_RUNS, read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    )
    folder = FOLDER / PAGES[preset]
    if not rows:
        assert not folder.exists(), f"{folder} has pages but no rows"
        return
    assert not bad
    pages = cells_of(rows)
    stored = sorted(p.stem for p in folder.glob("*.md"))
    assert stored == sorted([*pages, "index"])
    for task, cells in pages.items():
        page = (folder / f"{task}.md").read_text()
        assert page == task_page(task, cells, preset), task
        assert (folder / f"{task}-iqm.png").stat().st_size > 1000
    assert (folder / "index.md").read_text() == index_page(pages, preset)


@pytest.mark.parametrize("preset", sorted(PAGES))
def test_every_learner_row_names_a_kept_checkpoint(preset):
    rows = read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    learners = [r for r in rows if r["checkpoint"]]
    if preset == "suite":
        assert learners
    for r in learners:
        assert re.fullmatch(r"checkpoints/[\w.-]+\.pt", r["checkpoint"])
        assert (FOLDER / r["checkpoint"]).stat().st_size > 1000, r["checkpoint"]
