r"""Tables and figures of the single-learner study, from its ``runs`` rows.

- **Success rate**: successes / episodes, pooled over the repetitions of a
  (training setup, test setup, sensing, policy) combination. The spread of the
  per-repetition rates is reported beside it (``rep_sd``).
- **99% confidence interval** (Wilson) on the pooled counts: descriptive only.
  A learner's pooled episodes share the learner, so they are over-dispersed
  and no significance is drawn from them.
- **Significance** at the level of the training repetition
  (:mod:`baselines.scoring.stats`): the exact two-sided Wilcoxon signed-rank test of
  the per-repetition success rates, paired by repetition (every policy of
  repetition r is tested on the same seeded episodes), with Holm's correction
  over the comparisons of each table; ``*`` = Holm-adjusted p <= 0.01. With n
  repetitions the smallest attainable p is 2 / 2^n (0.25 for 3): a 3-repetition
  grid cannot show any difference as significant.
  Pairs tested: Fixed vs Extrapolation on each test setup; the learner (Fixed)
  vs each heuristic; local vs global sensing of the same learners.

The figures follow the paper's: bar pairs Fixed / Extrapolation with CI whiskers
(Fig. 3-5), local vs global (Fig. 6), failure causes vs robots and groups
(Fig. 8a-b), explored states vs robots and groups (Fig. 8c-d).

Example::

    python -m baselines paper-report --db results/quick/segswarm.sqlite \\
        --out results/quick
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import atomic_write
from baselines.engine.results import (
    no_rows_text,
    report_main,
    report_rows,
)
from baselines.learners import learner_title
from baselines.scoring.stats import (
    ALPHA,
    holm,
    min_signed_rank_p,
    signed_rank_p,
)
from baselines.studies.paper.cells import (
    Cell,
    aggregate,
    setup_label,
    setup_order,
    shown_failures,
    sorted_setups,
)
from baselines.studies.paper.figures import plot_all
from baselines.studies.paper.study import NO_TRAINING, RUNS, learner_of


def _pct(x: float) -> str:
    return "—" if math.isnan(x) else f"{100 * x:.0f}"


def _ci(c: Cell) -> str:
    lo, hi = c.ci
    return f"{_pct(c.rate)} [{_pct(lo)}, {_pct(hi)}]"


def rep_test(a: Cell, b: Cell) -> float:
    """Exact two-sided signed-rank p of ``a`` vs ``b`` over their shared repetitions.

    Paired by repetition: repetition r of every policy ran on the same seeded
    episodes. NaN when they share no repetition.
    """
    reps = sorted(set(a.rep_success) & set(b.rep_success))
    if not reps:
        return math.nan
    d = [a.rep_success[r] - b.rep_success[r] for r in reps]
    return signed_rank_p(d, "two-sided")


def _p(p: float, adjusted: float = math.nan) -> str:
    """``p`` and, where its Holm-adjusted value is <= ALPHA, a star."""
    if math.isnan(p):
        return "—"
    star = " *" if adjusted <= ALPHA else ""
    return (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}") + star


def _starred(ps: Sequence[float]) -> list[str]:
    """Each p formatted, starred where Holm's adjustment over ``ps`` is <= ALPHA."""
    return [_p(p, a) for p, a in zip(ps, holm(ps), strict=True)] if ps else []


def statistics_note(cells: dict[tuple[str, str, str, str], Cell]) -> str:
    """What the page's p-values are, and the smallest one its repetitions allow."""
    reps = sorted({len(c.rep_success) for c in cells.values()})
    n = min(reps) if reps else 0
    floor = min_signed_rank_p(n, "two-sided")
    text = (
        "**Statistics.** Success % pools the repetitions' episodes; the "
        "[99% CI] is the Wilson interval of that pooled count, a descriptive "
        "number. Every p is at the level of the training repetition: the exact "
        "two-sided Wilcoxon signed-rank test of the per-repetition success "
        "rates, paired by repetition (each repetition's policies ran on the same "
        "seeded episodes); * = p <= 0.01 after Holm's correction over the "
        f"comparisons of its table. Repetitions per cell: "
        f"{', '.join(map(str, reps))}."
    )
    if floor > ALPHA:
        text += (
            f" With {n} repetitions the smallest attainable p is {floor:.3g}, so "
            "no rank test can reach p <= 0.01: nothing on this page is "
            "significant, whatever the size of the difference."
        )
    return text + "\n"


def _cell_order(item: tuple[tuple[str, str, str, str], Cell]) -> tuple[Any, ...]:
    (train, test, sensing, policy), _ = item
    first = (0, 0) if train == NO_TRAINING else setup_order(train)
    return (first, setup_order(test), sensing, policy)


def matrix_table(
    cells: dict[tuple[str, str, str, str], Cell], sensing: str
) -> list[str]:
    """Success % of every policy (columns) on every test setup (rows).

    The last column compares the Fixed learner with the better of the ``goal``
    and ``follow`` heuristics on the same episodes (Fisher's exact test).
    """
    learner = learner_of(cells)
    sub = {k: c for k, c in cells.items() if k[2] == sensing}
    trains = sorted_setups(k[0] for k in sub if k[3] == learner)
    heur = sorted({k[3] for k in sub if k[0] == NO_TRAINING})
    head = [f"{learner}@{setup_label(t)}" for t in trains] + heur
    # Heuristics run with local sensing only: no rival column where there is none.
    rivalled = any(k[3] in ("goal", "follow") for k in sub)
    lines = [
        f"### Success rate (%), {sensing} sensing: policies x test setups",
        "",
        f"**bold** = Fixed (trained on the test setup); other {learner} columns are "
        "Extrapolation."
        + (
            " Last column: Fixed learner vs the better of goal/follow "
            "(chosen after seeing the data), p of the repetition-level signed-rank "
            "test (* = Holm p <= 0.01 over this column)."
            if rivalled
            else ""
        ),
        "",
        "| test | "
        + " | ".join(head)
        + (" | Fixed vs best heuristic |" if rivalled else " |"),
        "| --- " * (len(head) + 1 + rivalled) + "|",
    ]
    body: list[tuple[str, list[str], str, float]] = []
    for test in sorted_setups(k[1] for k in sub):
        row = []
        for t in trains:
            c = sub.get((t, test, sensing, learner))
            txt = _pct(c.rate) if c else ""
            row.append(f"**{txt}**" if c and c.kind == "fixed" else txt)
        for h in heur:
            c = sub.get((NO_TRAINING, test, sensing, h))
            row.append(_pct(c.rate) if c else "")
        fixed = sub.get((test, test, sensing, learner))
        rivals = [sub.get((NO_TRAINING, test, sensing, h)) for h in ("goal", "follow")]
        best = max((r for r in rivals if r), key=lambda r: r.rate, default=None)
        verdict, p = "", math.nan
        if fixed is not None and best is not None:
            p = rep_test(fixed, best)
            a, b = _pct(fixed.rate), _pct(best.rate)
            sign = "=" if a == b else ">" if fixed.rate > best.rate else "<"
            verdict = f"{a} {sign} {best.policy} {b}, "
        body.append((test, row, verdict, p))
    tested = [p for *_, p in body if not math.isnan(p)]
    marks = iter(_starred(tested))
    for test, row, verdict, p in body:
        tail = verdict + next(marks) if verdict and not math.isnan(p) else verdict
        end = f" | {tail} |" if rivalled else " |"
        lines.append(f"| {setup_label(test)} | " + " | ".join(row) + end)
    return [*lines, ""]


def markdown_tables(cells: dict[tuple[str, str, str, str], Cell]) -> str:
    """The results as Markdown: the matrix, per test setup every policy, pairs."""
    learner = learner_of(cells)
    lines: list[str] = []
    failures = shown_failures(cells)
    for sensing in sorted({k[2] for k in cells}, key=lambda s: s != "local"):
        lines += matrix_table(cells, sensing)
    sensings = sorted({k[2] for k in cells}, key=lambda s: s != "local")
    for sensing in sensings:
        sub = {k: c for k, c in cells.items() if k[2] == sensing}
        lines += [
            f"### Success rate (%) with 99% Wilson CI — {sensing} sensing",
            "",
            f"{learner}@S = {learner_title(learner)} trained on S (local sensing); "
            "Fixed when S is the "
            "test setup, else Extrapolation. p vs Fixed: repetition-level "
            "signed-rank test vs the Fixed learner of that test setup "
            "(* = Holm p <= 0.01 over this table).",
            "",
            "| test | policy | kind | success % [99% CI] | rep sd | "
            + "".join(f"{f} % | " for f in failures)
            + "steps | segregated % | explored states | p vs Fixed |",
            "|" + " --- |" * (9 + len(failures)),
        ]
        entries: list[tuple[str, Cell, float]] = []
        for test in sorted_setups(k[1] for k in sub):
            group = [c for k, c in sub.items() if k[1] == test]
            order = {"fixed": 0, "extrapolation": 1, "heuristic": 2}
            group.sort(key=lambda c: (order[c.kind], c.train, c.policy))
            fixed = next((c for c in group if c.kind == "fixed"), None)
            for c in group:
                p = (
                    rep_test(c, fixed)
                    if fixed is not None and c is not fixed
                    else float("nan")
                )
                entries.append((test, c, p))
        valid = [p for *_, p in entries if not math.isnan(p)]
        adjusted = iter(holm(valid))
        for test, c, p in entries:
            mark = _p(p, next(adjusted)) if not math.isnan(p) else _p(p)
            sd = float(np.std(c.rep_rates)) if len(c.rep_rates) > 1 else math.nan
            seg = _pct(float(np.mean(c.segregated)))
            expl = f"{np.mean(c.explored):.0f}" if c.explored else "—"
            lines.append(
                f"| {setup_label(test)} | {c.label} | {c.kind} | {_ci(c)} "
                f"| {_pct(sd)} | "
                + " | ".join(_pct(c.failure_rate(f)) for f in failures)
                + f" | {np.mean(c.steps):.0f} | {seg}"
                + f" | {expl} | {mark} |"
            )
        lines.append("")
    lines += _pairs_table(cells)
    lines += _local_global_table(cells)
    return "\n".join(lines)


def _pairs_table(cells: dict[tuple[str, str, str, str], Cell]) -> list[str]:
    learner = learner_of(cells)
    lines = [
        "### Fixed vs Extrapolation (local sensing)",
        "",
        "| train -> test | Fixed % | Extrapolation % | p (repetitions) | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    pairs = []
    for (train, test, sensing, policy), c in sorted(cells.items(), key=_cell_order):
        if policy != learner or sensing != "local" or c.kind != "extrapolation":
            continue
        fixed = cells.get((test, test, "local", learner))
        if fixed is None:  # no learner trained on the test setup: no pair
            continue
        pairs.append((train, test, fixed, c, rep_test(c, fixed)))
    valid = [p for *_, p in pairs if not math.isnan(p)]
    adjusted = iter(holm(valid))
    for train, test, fixed, c, p in pairs:
        adj = next(adjusted) if not math.isnan(p) else math.nan
        if adj <= ALPHA:
            verdict = "Extrapolation better" if c.rate > fixed.rate else "Fixed better"
        else:
            verdict = "no significant difference"
        lines.append(
            f"| {setup_label(train)} -> {setup_label(test)} | {_ci(fixed)} "
            f"| {_ci(c)} | {_p(p, adj)} | {verdict} |"
        )
    return [*lines, ""]


def _local_global_table(cells: dict[tuple[str, str, str, str], Cell]) -> list[str]:
    learner = learner_of(cells)
    lines = [
        "### Local vs global sensing at test time (learners trained with local)",
        "",
        "| train -> test | local % | global % | p (repetitions) |",
        "| --- | --- | --- | --- |",
    ]
    pairs = []
    for (train, test, sensing, policy), c in sorted(cells.items(), key=_cell_order):
        if policy != learner or sensing != "local":
            continue
        g = cells.get((train, test, "global", learner))
        if g is None:
            continue
        pairs.append((train, test, c, g, rep_test(c, g)))
    marks = iter(_starred([p for *_, p in pairs if not math.isnan(p)]))
    for train, test, c, g, p in pairs:
        mark = next(marks) if not math.isnan(p) else _p(p)
        lines.append(
            f"| {setup_label(train)} -> {setup_label(test)} | {_ci(c)} "
            f"| {_ci(g)} | {mark} |"
        )
    return [*lines, ""]


def report(db: str | Path, out: str | Path, preset: str | None = None) -> str:
    """Tables (written to ``out/results.md`` and returned) and figures.

    Invalid rows (:meth:`baselines.engine.results.Table.problems`: a hand edit, a
    partial write) are left out of the tables, and listed below them.
    """
    rows, note = report_rows(db, RUNS, preset)
    if not rows:
        return no_rows_text("results", note)
    cells = aggregate(rows)
    text = statistics_note(cells) + "\n" + markdown_tables(cells)
    if note:
        text += "\n" + note
    versions = sorted({str(r.get("env_version")) for r in rows})
    if len(versions) > 1:
        text += (
            f"\nWarning: these rows come from {len(versions)} versions of the env "
            f"({', '.join(versions)}): the env changed while the grid ran.\n"
        )
    fps = [f for c in cells.values() for f in c.fps]
    if fps:
        text += (
            f"\nTraining throughput: {np.mean(fps):.0f} frames/s "
            f"(min {np.min(fps):.0f}, max {np.max(fps):.0f}) over {len(rows)} rows.\n"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "results.md", lambda tmp: Path(tmp).write_text(text))
    plot_all(cells, out)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: tables and figures from a results database."""
    return report_main(
        report, "Tables and figures of a grid.", "folder for results.md and PNGs", argv
    )


if __name__ == "__main__":
    raise SystemExit(main())
