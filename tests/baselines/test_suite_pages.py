"""The stored task-suite pages are what their stored database gives."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest

from baselines.common import training_config
from baselines.engine.checkpoints import mismatches, provenance
from baselines.engine.results import read_rows, split_rows
from baselines.learners import get_learner
from baselines.studies.suite.ablation import ablations, report_ablation
from baselines.studies.suite.curves import curves_page, runs_of
from baselines.studies.suite.overview import (
    ABLATION_CURVES,
    ABLATION_PRESETS,
    ABLATIONS,
    PAGES,
    RETESTS,
    overview_page,
)
from baselines.studies.suite.presets import LEARNERS, STANDARD, SUITE_PRESETS
from baselines.studies.suite.report import cells_of, index_page, task_page
from baselines.studies.suite.retest import RETEST_MARK
from baselines.studies.suite.study import SUITE_RUNS, plan
from baselines.studies.suite.study import _uncell as uncell
from tests.baselines.suite_rows import markdown_table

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


@pytest.mark.parametrize(
    "preset",
    sorted(p for p in FOLDERS if p in SUITE_PRESETS) + sorted(ABLATION_PRESETS),
)
def test_every_kept_learner_is_the_one_the_runner_would_train_today(preset):
    # A preset's repetitions must all train under one config: a kept learner
    # whose record no longer matches its task would be trained otherwise by
    # the repetitions still to run (and retrained if its rows were redone).
    pytest.importorskip("torch")
    from baselines.learners.nets import load_checkpoint

    rows = read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
    kept = {Path(r["checkpoint"]).name for r in rows if r["checkpoint"]}
    tasks = {
        Path(t.checkpoint).name: t
        for t in plan(SUITE_PRESETS[preset], set(), FOLDER)
        if t.checkpoint
    }
    assert kept <= set(tasks)
    for name in sorted(kept):
        task = tasks[name]
        cfg = get_learner(task.policy).config(
            task.seed, uncell(task.train)[1], task.overrides
        )
        want = provenance(task, training_config(cfg))
        ckpt = load_checkpoint(FOLDER / "checkpoints" / name)
        assert mismatches(ckpt, want) == {}, name


def test_the_overview_is_regenerated_and_lists_every_task():
    pages = {name: _cells(name) for name in STANDARD if _cells(name)}
    text = (FOLDER / "index.md").read_text()
    assert text == overview_page(pages)
    assert set(PAGES) == set(STANDARD)
    from segswarm.tasks import TASKS

    listed = {row["task"].strip("[").split("]")[0] for row in _overview_rows()}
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


@pytest.mark.parametrize("preset", sorted(ABLATION_PRESETS))
def test_every_ablation_presets_curves_page_is_regenerated(preset):
    path = FOLDER / ABLATION_CURVES / f"{preset}.md"
    rows = read_rows(FOLDER / "suite.sqlite", SUITE_RUNS, preset)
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
        text = report_ablation(FOLDER / "suite.sqlite", base, variant)
        assert path.read_text() == text
        # an ablation preset's page names its sides' machines; a re-test's not
        assert ("Trained on" in text) == (RETEST_MARK not in variant)


def _overview_rows():
    """The overview table's rows as dicts (the test above ties it to the DB)."""
    text = (FOLDER / "index.md").read_text()
    header = next(ln for ln in text.splitlines() if ln.startswith("| rung |"))
    head = [c.strip() for c in header.strip("|").split("|")]
    return [
        dict(zip(head, cells, strict=True))
        for cells in markdown_table(text, "| rung |")
    ]


def test_the_readme_cites_the_stored_suite_numbers():
    """Every success % and repetition count the README's results paragraph
    states is one the overview holds: a floor, a ceiling, a learner's IQM, or
    a preset's repetitions done (the README is written by hand)."""
    readme = (FOLDER.parents[2] / "README.md").read_text()
    start = readme.index("Stored results (`docs/results/suite-v1/`")
    paragraph = readme[start : readme.index("\n\n", start)]
    rows = _overview_rows()
    stored = set()
    for row in rows:
        stored.add(row["floor"].split(" ")[0])
        stored.add(row["ceiling"])
        stored.add(row["IQM [95% CI]"].split(" ")[0])
    cited = re.findall(r"(\d+\.\d) %", paragraph)
    assert len(cited) >= 8, cited  # the paragraph still cites its numbers
    assert [c for c in cited if c not in stored] == []
    done: dict[str, int] = {}
    for row in rows:  # a preset is as far as its least-done learner
        if not row["preset"].startswith("`"):
            continue  # a candidate task outside the standard presets
        name, k = row["preset"].strip("`"), int(row["repetitions"].split(" of ")[0])
        done[name] = min(done.get(name, k), k)
    claims = re.findall(r"\(`([\w-]+)`,\s+(\d+)\s+repetitions", paragraph)
    claims += re.findall(
        r"the `([\w-]+)`\s+preset,\s+(\d+)\s+training\s+repetitions", paragraph
    )
    running = re.search(r"are still running:\s+([\d\s,and]+?)\s+of 10", paragraph)
    assert claims, "the paragraph says how many repetitions stand behind it"
    for name, count in claims:
        assert done[name] == int(count), (name, count)
    unfinished = sorted(n for n, k in done.items() if k < 10)
    if running is None:
        assert unfinished == [], f"{unfinished} are not complete: say so"
    else:
        # "(... `suite-maps`, and ... `suite-rest`, are still running: 8 and 7 of 10"
        said = paragraph[paragraph.rfind("(", 0, running.start()) : running.start()]
        names = re.findall(r"`(suite[\w-]*)`", said)
        counts = [int(k) for k in re.findall(r"\d+", running.group(1))]
        assert sorted(names) == unfinished
        assert counts == [done[n] for n in names]
