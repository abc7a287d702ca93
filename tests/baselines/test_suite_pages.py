"""The stored task-suite pages are what their stored database gives."""

from __future__ import annotations

import re
from pathlib import Path

from baselines.results import read_rows, split_rows
from baselines.suite_report import cells_of, index_page, task_page
from baselines.suite_study import SUITE_RUNS

FOLDER = Path(__file__).parents[2] / "docs" / "results" / "suite-v1"
PRESET = "suite"


def test_every_stored_page_is_regenerated_number_for_number():
    rows, bad = split_rows(
        SUITE_RUNS, read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, PRESET)
    )
    assert rows and not bad
    pages = cells_of(rows)
    stored = sorted(p.stem for p in (FOLDER / "pages").glob("*.md"))
    assert stored == sorted([*pages, "index"])
    for task, cells in pages.items():
        page = (FOLDER / "pages" / f"{task}.md").read_text()
        assert page == task_page(task, cells, PRESET), task
        assert (FOLDER / "pages" / f"{task}-iqm.png").stat().st_size > 1000
    assert (FOLDER / "pages" / "index.md").read_text() == index_page(pages, PRESET)


def test_every_learner_row_names_a_kept_checkpoint():
    rows = read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, PRESET)
    learners = [r for r in rows if r["checkpoint"]]
    assert learners
    for r in learners:
        assert re.fullmatch(r"checkpoints/[\w.-]+\.pt", r["checkpoint"])
        assert (FOLDER / r["checkpoint"]).stat().st_size > 1000, r["checkpoint"]
