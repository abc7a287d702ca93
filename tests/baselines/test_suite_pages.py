"""The stored task-suite pages are what their stored database gives."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest

from baselines.results import read_rows, split_rows
from baselines.suite_ablation import ablation_page, ablations
from baselines.suite_curves import curves_page, runs_of
from baselines.suite_overview import (
    ABLATIONS,
    PAGES,
    RETESTS,
    overview_page,
)
from baselines.suite_presets import LEARNERS, STANDARD
from baselines.suite_report import cells_of, index_page, task_page
from baselines.suite_study import SUITE_RUNS

FOLDER = Path(__file__).parents[2] / "docs" / "results" / "suite-v1"


FOLDERS = {**PAGES, **RETESTS}


@functools.cache
def _cells(preset):
    """A stored preset's task pages' cells ({} without rows); built once a process."""
    rows, bad = split_rows(
        SUITE_RUNS, read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    )
    assert not bad, f"{preset} has invalid rows"
    return cells_of(rows) if rows else {}


@pytest.mark.parametrize("preset", sorted(FOLDERS))
def test_every_stored_page_is_regenerated_number_for_number(preset):
    folder = FOLDER / FOLDERS[preset]
    pages = _cells(preset)
    if not pages:
        assert not folder.exists(), f"{folder} has pages but no rows"
        return
    stored = sorted(p.stem for p in folder.glob("*.md"))
    assert stored == sorted([*pages, "index"])
    for task, cells in pages.items():
        page = (folder / f"{task}.md").read_text()
        assert page == task_page(task, cells, preset), task
        assert (folder / f"{task}-iqm.png").stat().st_size > 1000
    assert (folder / "index.md").read_text() == index_page(pages, preset)


@pytest.mark.parametrize("preset", sorted(FOLDERS))
def test_every_learner_row_names_a_kept_checkpoint(preset):
    rows = read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    learners = [r for r in rows if r["checkpoint"]]
    if preset == "suite":
        assert learners
    for r in learners:
        assert re.fullmatch(r"checkpoints/[\w.-]+\.pt", r["checkpoint"])
        assert (FOLDER / r["checkpoint"]).stat().st_size > 1000, r["checkpoint"]


def test_the_overview_is_regenerated_and_lists_every_task():
    pages = {name: _cells(name) for name in STANDARD if _cells(name)}
    text = (FOLDER / "index.md").read_text()
    assert text == overview_page(pages)
    assert set(PAGES) == set(STANDARD)
    from segswarm.tasks import TASKS

    body = [ln for ln in text.splitlines() if ln.startswith("| ") and "---" not in ln]
    listed = {ln.split(" | ")[1].strip("[]").split("]")[0] for ln in body[1:]}
    assert listed == set(TASKS)
    # A preset with rows has its pages; one without has none yet.
    for name, folder in PAGES.items():
        assert (FOLDER / folder / "index.md").exists() == (name in pages), name


@pytest.mark.parametrize("preset", sorted(STANDARD))
def test_every_stored_curves_page_is_regenerated(preset):
    path = FOLDER / "curves" / f"{preset}.md"
    rows, _ = split_rows(
        SUITE_RUNS, read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    )
    assert path.exists() == any(r["policy"] in LEARNERS for r in rows)
    if path.exists():
        page = curves_page(preset, runs_of(FOLDER / "suite.sqlite", preset))
        assert path.read_text() == page


@pytest.mark.parametrize(("base", "variant"), sorted(ABLATIONS))
def test_every_stored_ablation_is_regenerated(base, variant):
    path = FOLDER / "ablations" / f"{ABLATIONS[base, variant]}.md"
    found = ablations(FOLDER / "suite.sqlite", base, variant)
    assert path.exists() == bool(found)
    if found:
        assert path.read_text() == ablation_page(base, variant, found)
