"""Results pages of the task-suite study (:mod:`baselines.studies.suite.study`).

Every number on a page is at the level of the **training repetition**: a
policy's score in a repetition is its success rate on that repetition's K test
episodes, and the learner's repetition r is compared with each heuristic's
repetition r, which ran on the same seeded episodes. Per (setup, split) cell
and policy (:mod:`baselines.scoring.stats`):

- **mean** and **IQM [95 % CI]** of the repetitions' success rates (stratified
  bootstrap, percentile interval, 2,000 resamples, seeded);
- the **floor**: the best heuristic of the floor family by mean success in
  this study; the **ceiling**: the scripted policy in the learner's seat;
- the learner's **normalised score** (mean - floor) / (ceiling - floor)
  (:func:`segswarm.tasks.normalised_score`; ``—`` where the gap is < 0.05);
- **P(learner > heuristic)**, the probability of improvement, with its
  interval;
- **p**: the exact one-sided Wilcoxon signed-rank test of the learner's
  repetitions against the heuristic's on the same episodes
  (:func:`baselines.scoring.stats.signed_rank_p`), and **Holm p**: Holm's adjustment
  over the family of every (learner, heuristic) comparison on the page. A
  verdict is starred where Holm p <= 0.01;
- **how the episodes ended**: each policy's successes and failures by kind
  (collision, lost, captured, timeout, obstacle), as % of its episodes pooled
  over the repetitions every policy of the cell has - descriptive, no test.

Figures: the IQM with its interval per policy and cell, and the performance
profiles (fraction of repetitions above each success rate). Command::

    python -m baselines report --db results/suite/segswarm.sqlite --out DIR
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import Setup, atomic_write
from baselines.engine.results import (
    no_rows_text,
    report_rows,
)
from baselines.scoring.heuristics import HEURISTICS
from baselines.scoring.outcomes import OUTCOME_COLUMNS, OUTCOME_DEFAULTS
from baselines.scoring.stats import (
    ALPHA,
    LEVEL,
    holm,
    iqm,
    min_signed_rank_p,
    probability_of_improvement,
    probability_of_improvement_ci,
    signed_rank_p,
    stratified_bootstrap_ci,
)
from baselines.studies.suite.figures import plot_task
from baselines.studies.suite.presets import CEILINGS
from baselines.studies.suite.study import SUITE_RUNS
from segswarm.tasks import TASKS, normalised_score


@dataclass(frozen=True)
class Line:
    """One policy in one (task, setup, split) cell: its repetitions' scores."""

    task: str
    setup: str
    split: str
    policy: str
    scores: dict[int, float]  # repetition -> success rate
    episodes: int  # test episodes per repetition (the smallest, if they differ)
    # how its episodes ended: repetition -> outcome column -> count
    ends: dict[int, dict[str, int]] = field(default_factory=dict)

    @property
    def values(self) -> np.ndarray:
        """The success rates, in repetition order."""
        return np.array([self.scores[r] for r in sorted(self.scores)])

    @property
    def mean(self) -> float:
        """Mean success over repetitions."""
        return float(self.values.mean())

    @property
    def iqm(self) -> float:
        """Interquartile mean over repetitions."""
        return iqm(self.values)

    @cached_property
    def ci(self) -> tuple[float, float]:
        """Stratified-bootstrap 95 % interval of the IQM."""
        return stratified_bootstrap_ci(self.values)


@dataclass(frozen=True)
class Comparison:
    """A learner against one heuristic of the same cell, paired by repetition."""

    learner: Line
    heuristic: Line
    repetitions: int  # repetitions both have
    poi: float
    poi_ci: tuple[float, float]
    p: float
    holm_p: float = math.nan


def lines_of(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str, str, str], Line]:
    """Each (task, setup, split, policy) line of the rows."""
    acc: dict[tuple[str, str, str, str], dict[int, float]] = {}
    eps: dict[tuple[str, str, str, str], int] = {}
    ends: dict[tuple[str, str, str, str], dict[int, dict[str, int]]] = {}
    for r in rows:
        key = (r["task"], r["setup"], r["split"], r["policy"])
        acc.setdefault(key, {})[r["repetition"]] = r["success"] / r["episodes"]
        eps[key] = min(eps.get(key, r["episodes"]), r["episodes"])
        ends.setdefault(key, {})[r["repetition"]] = {  # a later column: 0 if absent
            f: (r.get(f) or 0) if f in OUTCOME_DEFAULTS else r[f]
            for f in OUTCOME_COLUMNS
        }
    return {
        k: Line(*k, scores=v, episodes=eps[k], ends=ends[k]) for k, v in acc.items()
    }


def compare(learner: Line, heuristic: Line) -> Comparison:
    """The paired repetition-level comparison of ``learner`` with ``heuristic``."""
    reps = sorted(set(learner.scores) & set(heuristic.scores))
    x = np.array([learner.scores[r] for r in reps])
    y = np.array([heuristic.scores[r] for r in reps])
    if not reps:
        return Comparison(learner, heuristic, 0, math.nan, (math.nan,) * 2, math.nan)
    return Comparison(
        learner,
        heuristic,
        len(reps),
        probability_of_improvement(x, y),
        probability_of_improvement_ci(x, y),
        signed_rank_p(x - y, "greater"),
    )


def _order(policy: str) -> tuple[int, int]:
    if policy in HEURISTICS:
        return (0, HEURISTICS.index(policy))
    if policy in CEILINGS:
        return (1, CEILINGS.index(policy))
    return (2, 0)


def _label(setup: str) -> str:
    """A stored setup key as the pages show it (``"10x3"`` -> ``"10r×3g"``)."""
    return Setup.parse(setup).label


def _setup_key(setup: str) -> tuple[int, int]:
    s = Setup.parse(setup)
    return (s.groups, s.robots)


@dataclass(frozen=True)
class Cell:
    """Every line of one (task, setup, split), its floor, ceiling, comparisons."""

    task: str
    setup: str
    split: str
    lines: tuple[Line, ...]
    comparisons: tuple[Comparison, ...]

    @property
    def heuristics(self) -> list[Line]:
        """The floor family's lines."""
        return [ln for ln in self.lines if ln.policy in HEURISTICS]

    @property
    def floor(self) -> Line | None:
        """The best heuristic by mean success (the first of a tie, family order)."""
        h = self.heuristics
        return max(h, key=lambda ln: ln.mean) if h else None

    @property
    def ceiling(self) -> Line | None:
        """The commanded ceiling's line."""
        return next((ln for ln in self.lines if ln.policy == "ceiling"), None)

    def normalised(self, line: Line) -> float:
        """(mean - floor) / (ceiling - floor), NaN without both."""
        if self.floor is None or self.ceiling is None:
            return math.nan
        return normalised_score(line.mean, self.floor.mean, self.ceiling.mean)


def cells_of(rows: Sequence[dict[str, Any]]) -> dict[str, list[Cell]]:
    """Per task, its cells, with comparisons Holm-adjusted over the task's page."""
    lines = lines_of(rows)
    keys = sorted(
        {(t, s, sp) for t, s, sp, _ in lines},
        key=lambda k: (_setup_key(k[1]), k[2] != "test"),
    )
    out: dict[str, list[Cell]] = {}
    for task, setup, split in keys:
        here = sorted(
            (ln for k, ln in lines.items() if k[:3] == (task, setup, split)),
            key=lambda ln: _order(ln.policy),
        )
        comps = tuple(
            compare(lrn, h)
            for lrn in here
            if lrn.policy not in HEURISTICS and lrn.policy not in CEILINGS
            for h in here
            if h.policy in HEURISTICS
        )
        out.setdefault(task, []).append(Cell(task, setup, split, tuple(here), comps))
    for task, cells in out.items():
        family = [c for cell in cells for c in cell.comparisons]
        adjusted = holm([c.p for c in family])
        fixed = iter(
            Comparison(**{**c.__dict__, "holm_p": a})
            for c, a in zip(family, adjusted, strict=True)
        )
        out[task] = [
            Cell(
                c.task,
                c.setup,
                c.split,
                c.lines,
                tuple(next(fixed) for _ in c.comparisons),
            )
            for c in cells
        ]
    return out


# -- Markdown ------------------------------------------------------------------------


def _pct(x: float) -> str:
    return "—" if math.isnan(x) else f"{100 * x:.1f}"


def _num(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:.2f}"


def _p(p: float) -> str:
    if math.isnan(p):
        return "—"
    return f"{p:.2e}" if p < 1e-3 else f"{p:.4f}"


def _star(holm_p: float) -> str:
    return " *" if not math.isnan(holm_p) and holm_p <= ALPHA else ""


def policy_table(cell: Cell) -> list[str]:
    """Every policy of a cell: role, repetitions, mean, IQM [CI], normalised."""
    floor = cell.floor
    lines = [
        "| policy | role | repetitions | episodes each | mean success % "
        f"| IQM % [{100 * LEVEL:.0f}% CI] | normalised |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for ln in cell.lines:
        if ln.policy in HEURISTICS:
            role = "floor" if ln is floor else "heuristic"
        elif ln.policy in CEILINGS:
            role = "ceiling" if ln.policy == "ceiling" else "ceiling (discrete)"
        else:
            role = "learner"
        lo, hi = ln.ci
        norm = cell.normalised(ln) if role == "learner" else math.nan
        lines.append(
            f"| {ln.policy} | {role} | {len(ln.scores)} | {ln.episodes} "
            f"| {_pct(ln.mean)} | {_pct(ln.iqm)} [{_pct(lo)}, {_pct(hi)}] "
            f"| {_num(norm)} |"
        )
    return lines


def shared_repetitions(cell: Cell) -> list[int]:
    """The repetitions every policy of the cell has (the same test episodes)."""
    reps = [set(ln.ends) for ln in cell.lines]
    return sorted(set.intersection(*reps)) if reps else []


def outcome_table(cell: Cell) -> list[str]:
    """How each policy's episodes ended, % of its episodes in the cell.

    Descriptive, no test: each policy's episodes of the repetitions every
    policy of the cell has (:func:`shared_repetitions`), pooled, so that every
    row counts the same seeded episodes; the sentence above the table says how
    many. An outcome added after the first databases (``obstacle``) shows only
    where some policy of the cell has one.
    """
    reps = shared_repetitions(cell)
    pooled = [
        {f: sum(ln.ends[r][f] for r in reps) for f in OUTCOME_COLUMNS}
        for ln in cell.lines
    ]
    shown = [
        f
        for f in OUTCOME_COLUMNS
        if f not in OUTCOME_DEFAULTS or any(counts[f] for counts in pooled)
    ]
    lines = [
        "How the episodes ended (descriptive): each policy's episodes of the "
        f"{len(reps)} repetition(s) every policy here has, pooled.",
        "",
        "| policy | episodes | " + " | ".join(f"{f} %" for f in shown) + " |",
        "| --- | --- |" + " --- |" * len(shown),
    ]
    for ln, counts in zip(cell.lines, pooled, strict=True):
        total = sum(counts.values())
        pct = [_pct(counts[f] / total) if total else "—" for f in shown]
        lines.append(f"| {ln.policy} | {total} | " + " | ".join(pct) + " |")
    return lines


def comparison_table(cell: Cell) -> list[str]:
    """Each learner against each heuristic: P(improvement), p, Holm p."""
    lines = [
        "| learner | vs | repetitions | P(learner > it) [95% CI] "
        "| p (signed-rank, one-sided) | Holm p |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    floor = cell.floor
    for c in cell.comparisons:
        name = c.heuristic.policy + (" (floor)" if c.heuristic is floor else "")
        lo, hi = c.poi_ci
        lines.append(
            f"| {c.learner.policy} | {name} | {c.repetitions} "
            f"| {c.poi:.3f} [{lo:.3f}, {hi:.3f}] | {_p(c.p)} "
            f"| {_p(c.holm_p)}{_star(c.holm_p)} |"
        )
    return lines


#: Said on every page whose verdicts are against the hand-written floor.
SUPERSEDED = (
    "```{note}\n"
    "The floor on this page is the best of the hand-written heuristics, and "
    "its verdicts (Holm p vs floor, P(> floor)) are superseded: a searched, "
    "memoryless rule (`rule-search`) beats these floors and the learners. "
    "The confirmatory comparison against the searched floor is "
    "[floor-search](../../floor-search/index.md).\n"
    "```"
)


def task_page(task: str, cells: Sequence[Cell], preset: str | None) -> str:
    """The Markdown results page of one task."""
    info = TASKS.get(task)
    title = info.title if info else task
    family = sum(len(c.comparisons) for c in cells)
    reps = sorted({len(ln.scores) for c in cells for ln in c.lines})
    lines = [
        f"# {title} (`{task}`){f' — preset {preset}' if preset else ''}",
        "",
    ]
    if info:
        lines += [info.summary, ""]
    lines += [SUPERSEDED, ""]
    n_min = min(reps) if reps else 0
    lines += [
        f"Repetitions (trainings, the unit of every statistic): "
        f"{', '.join(map(str, reps))}. Each repetition's policies ran on the "
        "same seeded test episodes. IQM: interquartile mean over repetitions, "
        "stratified-bootstrap 95% interval. p: exact one-sided Wilcoxon "
        "signed-rank test, learner's repetitions vs the heuristic's on the same "
        f"episodes; Holm p: adjusted over the {family} comparisons on this page; "
        f"* = Holm p <= {ALPHA}. With {n_min} repetitions the smallest "
        f"attainable p is {min_signed_rank_p(n_min):.4g}"
        + (
            ", so no comparison can reach p <= 0.01."
            if min_signed_rank_p(n_min) > ALPHA
            else "."
        ),
        "",
    ]
    for cell in cells:
        split = (
            "scored among held-out teammates (split test)"
            if cell.split == "test" and info and info.test_fields
            else "scored among training teammates (split train)"
            if cell.split == "train"
            else "split test"
        )
        floor, ceil = cell.floor, cell.ceiling
        gap = (
            f"floor {_pct(floor.mean)} % ({floor.policy}), ceiling {_pct(ceil.mean)} %"
            if floor and ceil
            else ""
        )
        lines += [
            f"## {_label(cell.setup)}, {split}",
            "",
            gap,
            "",
            *policy_table(cell),
            "",
        ]
        if cell.comparisons:
            lines += [*comparison_table(cell), ""]
        lines += [*outcome_table(cell), ""]
    lines += [
        f"![IQM per policy]({task}-iqm.png)",
        "",
        f"![performance profiles]({task}-profiles.png)",
        "",
    ]
    return "\n".join(lines)


def learner_lines(cell: Cell, link: str | None = None) -> list[tuple[str, ...]]:
    """Per learner of a cell, the index's columns.

    Task (a link to its page, ``link`` or the task's own), setup, split, floor,
    ceiling, learner, repetitions, IQM [CI], normalised, P(> floor), Holm p.
    """
    floor, ceil = cell.floor, cell.ceiling
    fl = f"{_pct(floor.mean)} ({floor.policy})" if floor else "—"
    ce = _pct(ceil.mean) if ceil else "—"
    out: list[tuple[str, ...]] = []
    for ln in cell.lines:
        if ln.policy in HEURISTICS or ln.policy in CEILINGS:
            continue
        comp = next(
            (c for c in cell.comparisons if c.learner is ln and c.heuristic is floor),
            None,
        )
        lo, hi = ln.ci
        out.append(
            (
                f"[{cell.task}]({link or f'{cell.task}.md'})",
                _label(cell.setup),
                cell.split,
                fl,
                ce,
                ln.policy,
                str(len(ln.scores)),
                f"{_pct(ln.iqm)} [{_pct(lo)}, {_pct(hi)}]",
                _num(cell.normalised(ln)),
                f"{comp.poi:.3f}" if comp else "—",
                (_p(comp.holm_p) + _star(comp.holm_p)) if comp else "—",
            )
        )
    return out


def index_page(pages: dict[str, list[Cell]], preset: str | None) -> str:
    """The index: one line per (task, setup, split) with floor, ceiling, learners."""
    lines = [
        f"# Task-suite results{f' — preset {preset}' if preset else ''}",
        "",
        "Success % (mean over repetitions); learner: IQM [95% CI], normalised "
        "score, and whether it beats the floor (Holm p <= 0.01, one-sided "
        "signed-rank over repetitions).",
        "",
        "| task | setup | split | floor | ceiling | learner | repetitions "
        "| IQM [95% CI] | normalised | P(> floor) | Holm p vs floor |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    order = {name: i for i, name in enumerate(TASKS)}
    for task in sorted(pages, key=lambda t: order.get(t, len(order))):
        for cell in pages[task]:
            lines += ["| " + " | ".join(r) + " |" for r in learner_lines(cell)]
    return "\n".join(lines) + "\n"


def report(db: str | Path, out: str | Path, preset: str | None = None) -> str:
    """Write ``OUT/index.md``, one page and two figures per task; return the index."""
    rows, note = report_rows(db, SUITE_RUNS, preset)
    if not rows:
        return no_rows_text("results", note)
    return write_pages(cells_of(rows), out, preset, note)


def write_pages(
    pages: dict[str, list[Cell]], out: str | Path, preset: str | None, note: str = ""
) -> str:
    """Write the pages, figures and index of :func:`cells_of`'s ``pages``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for task, cells in pages.items():
        _write(out / f"{task}.md", task_page(task, cells, preset))
        plot_task(task, cells, out)
    index = index_page(pages, preset) + (f"\n{note}" if note else "")
    _write(out / "index.md", index)
    return index


def _write(path: Path, text: str) -> None:
    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    atomic_write(path, write)
