"""The standard task suite at a glance: every task of the ladder, one page.

The standard suite is the presets of :data:`baselines.studies.suite.presets.STANDARD`,
which together cover every task once, at one setup each. Their results live in
one database; each preset's pages (:mod:`baselines.studies.suite.report`) go into its
own folder (:data:`PAGES`), and the overview - one row per (task, split,
learner) in ladder order, with the floor, the ceiling, the repetitions done and
the verdict against the floor - goes into ``index.md`` beside them. A task whose
preset has not run yet is listed as such, so the page shows what stands behind
the suite's claims and what does not yet. Every statistic is the one of the
task's own page (the Holm family is that page's comparisons). Command::

    python -m baselines standard --db DB --out docs/results/suite-v1
"""

from __future__ import annotations

from pathlib import Path

from baselines.common import Setup, atomic_write
from baselines.engine.results import report_rows
from baselines.studies.suite.ablation import report_ablation
from baselines.studies.suite.curves import report_curves
from baselines.studies.suite.presets import LEARNERS, STANDARD, SUITE_PRESETS
from baselines.studies.suite.report import (
    SUPERSEDED,
    Cell,
    cells_of,
    learner_lines,
    write_pages,
)
from baselines.studies.suite.study import SUITE_RUNS
from segswarm.tasks import TASKS

#: Each standard preset's pages folder, under the overview's folder.
PAGES = {
    "suite": "pages",
    "suite-adhoc": "pages-adhoc",
    "suite-maps": "pages-maps",
    "suite-rest": "pages-rest",
}


#: Stored beside them: re-tests of kept learners
#: (:mod:`baselines.studies.suite.retest`), preset -> pages folder ...
RETESTS = {
    "suite@greedy": "pages-greedy",
    "suite-adhoc@greedy": "pages-adhoc-greedy",
    "suite@epsilon": "pages-epsilon",
    "suite-maps@epsilon": "pages-maps-epsilon",
}
#: ... and ablations (:mod:`baselines.studies.suite.ablation`), (base, variant) ->
#: page name under ``ablations/``.
ABLATIONS = {
    ("suite", "suite@greedy"): "greedy-paper",
    ("suite-adhoc", "suite-adhoc@greedy"): "greedy-adhoc",
    ("suite", "suite@epsilon"): "epsilon-suite",
    ("suite-maps", "suite-maps@epsilon"): "epsilon-maps",
    ("suite", "ablation-ppo-lr"): "ppo-lr",
    ("suite", "ablation-ppo-entropy"): "ppo-entropy",
    ("suite", "ablation-ppo-entropy-decay"): "ppo-entropy-decay",
    ("suite-maps", "ablation-ddqn-best"): "ddqn-best",
}
#: The ablations whose variant is a preset of its own (it trained learners,
#: so it has training curves, written under ``ABLATION_CURVES``).
ABLATION_PRESETS = tuple(v for _, v in ABLATIONS if v in SUITE_PRESETS)
ABLATION_CURVES = Path("curves") / "ablations"


def overview_page(pages: dict[str, dict[str, list[Cell]]]) -> str:
    """The overview of the standard presets' pages (preset -> task -> cells)."""
    lines = [
        "# The standard task suite: every task",
        "",
        "One row per task of the ladder, split and learner, from the presets "
        f"{', '.join(f'`{p}`' for p in STANDARD)}, which together cover every "
        "task once. Success % (mean over repetitions, each on the preset's "
        "paired test episodes, 200 in every standard preset); learner: "
        "repetitions done of the preset's, IQM [95% CI] "
        "over repetitions, normalised score, probability of improvement over "
        "the floor and Holm p vs the floor (one-sided signed-rank over "
        "repetitions, Holm over the task page's comparisons; * = Holm p <= "
        "0.01). Follow a task's link for all its policies and comparisons.",
        "",
        SUPERSEDED.replace("../../", "../"),
        "",
        "| rung | task | setup | split | preset | floor | ceiling | learner "
        "| repetitions | IQM [95% CI] | normalised | P(> floor) | Holm p vs floor |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "| --- |",
    ]
    where = {t: name for name in STANDARD for t in SUITE_PRESETS[name].tasks}
    for task, info in sorted(TASKS.items(), key=lambda kv: kv[1].rung):
        name = where.get(task)
        if name is None:  # a candidate task, measured apart (claim-screen)
            setups = ", ".join(Setup.parse(s).label for s in info.setups)
            lines.append(
                f"| {info.rung} | {task} | {setups} | — | not in the standard "
                "presets | — | — | candidate claim task: see its screen | — | — "
                "| — | — | — |"
            )
            continue
        preset = SUITE_PRESETS[name]
        cells = pages.get(name, {}).get(task, [])
        learners = [r for c in cells for r in learner_lines(c)]
        if not learners:  # nothing run, or only its comparison policies so far
            setups = ", ".join(Setup.parse(s).label for s in preset.setups(task))
            lines.append(
                f"| {info.rung} | {task} | {setups} | — | `{name}` "
                "| — | — | not run yet | 0 of "
                f"{preset.repetitions} | — | — | — | — |"
            )
            continue
        link = f"{PAGES[name]}/{task}.md"
        for cell in cells:
            for row in learner_lines(cell, link):
                lines.append(
                    f"| {info.rung} | {row[0]} | {row[1]} | {row[2]} | `{name}` "
                    f"| {' | '.join(row[3:5])} | {row[5]} "
                    f"| {row[6]} of {preset.repetitions} | {' | '.join(row[7:])} |"
                )
    curves = [
        f"[{name}](curves/{name}.md)"
        for name in STANDARD
        if _has_learners(pages.get(name, {}))
    ]
    if curves:
        lines += [
            "",
            "The kept learners' training curves beside their test success, per "
            f"preset: {', '.join(curves)}.",
        ]
    return "\n".join(lines) + "\n"


def _pages(db: str | Path, name: str) -> tuple[dict[str, list[Cell]], str]:
    """A preset's task pages' cells (empty without valid rows) and its note."""
    rows, note = report_rows(db, SUITE_RUNS, name)
    return (cells_of(rows) if rows else {}), note


def _has_learner_rows(db: str | Path, preset: str) -> bool:
    rows, _ = report_rows(db, SUITE_RUNS, preset)
    return any(r["policy"] in LEARNERS for r in rows)


def _has_learners(pages: dict[str, list[Cell]]) -> bool:
    return any(
        line.policy in LEARNERS
        for cells in pages.values()
        for cell in cells
        for line in cell.lines
    )


def report_standard(db: str | Path, out: str | Path) -> str:
    """Every stored page: the standard presets', re-tests', ablations', overview.

    Each standard preset's pages go into ``OUT/<PAGES>``, each re-test's into
    ``OUT/<RETESTS>``, each ablation into ``OUT/ablations/<ABLATIONS>.md``
    (those with rows), each standard preset's learners' training curves into
    ``OUT/curves/<preset>.md`` (:mod:`baselines.studies.suite.curves`), each
    ablation preset's into ``OUT/curves/ablations/<preset>.md``, and the
    overview into ``OUT/index.md``. Each preset's rows are summarised once
    (the curves pages read their learner rows and checkpoints again).
    """
    out = Path(out)
    standard = {}
    for name, folder in {**PAGES, **RETESTS}.items():
        cells, note = _pages(db, name)
        if cells:
            write_pages(cells, out / folder, name, note)
            if name in STANDARD:
                standard[name] = cells
                if _has_learners(cells):
                    report_curves(db, name, out / "curves")
    for (base, variant), page in ABLATIONS.items():
        # written only where the two presets share a learner line
        report_ablation(db, base, variant, out / "ablations" / f"{page}.md")
        if variant in ABLATION_PRESETS and _has_learner_rows(db, variant):
            report_curves(db, variant, out / ABLATION_CURVES)
    text = overview_page(standard)
    atomic_write(out / "index.md", lambda tmp: Path(tmp).write_text(text))
    return text
