r"""Learners against the searched floor: the confirmatory comparisons, by repetition.

The floor of a task is the searched one (the ``rule-search`` learner of a
floor-search preset: the best memoryless rule found, on training episodes,
with a learner's interaction budget). Its repetition r ran on the same test
episodes as repetition r of every learner of the standard presets (the test
seeds depend on the base seed, the repetition, the cell and the split only;
checked row by row here), so each learner's repetition is paired with the
floor's.

**The confirmatory family** is every (learner, claim task) of the floor
preset's cells, on the scoring split (``test``), each learner acting as its
study tests it (a re-test acting another way, ``<preset>@<mode>``, is
exploratory: one learner, one confirmatory row): for each, the one-sided exact
signed-rank test of "the learner succeeds more often than the floor" over the
paired repetitions, Holm-adjusted over the family (the other cells'
comparisons are shown, unadjusted, as exploratory); a learner *beats the floor*
on a task where the adjusted p is at most 0.01 and its probability of
improvement over the floor is at least 0.75. Every other number on the page is
descriptive. **Claim tasks** are those where the best policy measured on the
cell that acts in the learner's action set (learners, floor, hand-written
heuristics, the scripted policy snapped to the learner's actions, the scripted
policy imitated from the learner's observation) is at least 25 points above
the floor's mean: elsewhere the search leaves too little room for a learner to
show anything. The scripted policy with its own velocities is a reference
shown beside them, not counted: no action of the learner slows down, so room
only it reaches is room no policy of the task can take.

Command::

    python -m baselines confirm \
        --floor-db docs/results/floor-search/floor-search.sqlite \
        --db docs/results/suite-v1/suite.sqlite \
        --out docs/results/floor-search/index.md
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import Setup, atomic_write
from baselines.engine.results import report_rows
from baselines.learners import is_learner
from baselines.scoring.stats import (
    holm,
    iqm,
    min_signed_rank_p,
    stratified_bootstrap_ci,
)
from baselines.studies.suite.pairing import (
    FLOOR,
    REFERENCES,
    pairings,
    rate,
)
from baselines.studies.suite.pairing import label as row_label
from baselines.studies.suite.presets import (
    LEARNER_PRESETS,
    STANDARD_LEARNERS,
    SUITE_PRESETS,
)
from baselines.studies.suite.retest import RETEST_MARK
from baselines.studies.suite.study import SUITE_RUNS

#: The scripted policy with its own continuous velocities in the learner's seat:
#: it acts outside the learner's action set (every action of which moves at
#: full speed, or stays), so it is shown beside "best known", not in it.
CONTINUOUS = "ceiling"
ALPHA = 0.01
#: P(learner > floor) a confirmed win needs besides the adjusted p.
MIN_IMPROVEMENT = 0.75
#: Points (of success %) between the best policy and the floor a claim task needs.
CLAIM_GAP = 25.0


def _checkpoints(
    folder: Path, rows: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]] | None:
    """The rows' kept learners, loaded; None if any is not beside the database."""
    from baselines.learners.nets import load_checkpoint

    out = []
    for r in rows:
        path = folder / str(r.get("checkpoint") or "")
        if not r.get("checkpoint") or not path.is_file():
            return None
        out.append(load_checkpoint(path))
    return out


def _kept_heuristics(folder: Path, rows: Sequence[Mapping[str, Any]]) -> str:
    """How many of the floor's searches kept a hand-written heuristic, and which."""
    ckpts = _checkpoints(folder, rows)
    if ckpts is None:
        return "?"  # a learner not kept beside the database
    kept = [c.get("kept", "rule") for c in ckpts]
    kept = [k for k in kept if k != "rule"]
    names = ", ".join(sorted(set(kept)))
    return f"{len(kept)} of {len(rows)}" + (f" ({names})" if names else "")


def _fit_accuracy(folder: Path, rows: Sequence[Mapping[str, Any]]) -> str:
    """The imitation runs' last-round training accuracy, mean over the runs.

    The share of the expert's actions its classifier matches from the
    learner's observation, on the pairs it was fitted to.
    """
    got = [
        float(c["history"][-1]["accuracy"])
        for c in _checkpoints(folder, rows) or []
        if c.get("history")
    ]
    return (
        f"; fits {100 * float(np.mean(got)):.0f} % of the expert's actions"
        if got
        else ""
    )


def _best(means: Mapping[str, Sequence[float]]) -> tuple[str, float]:
    """The policy with the highest mean, and that mean ('', NaN if none)."""
    if not means:
        return "", math.nan
    best = max(means, key=lambda p: float(np.mean(means[p])))
    return best, float(np.mean(means[best]))


def _normalised(mean: float, floor: float, top: float) -> str:
    """(mean - floor) / (top - floor): 0 at the floor, 1 at the best measured."""
    if math.isnan(floor) or not top > floor:
        return "—"
    return f"{(mean - floor) / (top - floor):+.2f}"


def _pct(x: float) -> str:
    return "—" if math.isnan(x) else f"{100 * x:.1f}"


def _ci(rates: Sequence[float]) -> str:
    if len(rates) < 2:
        return ""
    lo, hi = stratified_bootstrap_ci(list(rates), iqm)
    return f" [{100 * lo:.1f}, {100 * hi:.1f}]"


def _test_rows(
    rows: Sequence[Mapping[str, Any]], task: str, setup: str, policy: str | None = None
) -> list[Mapping[str, Any]]:
    return [
        r
        for r in rows
        if (r["task"], r["setup"], r["split"]) == (task, setup, "test")
        and (policy is None or r["policy"] == policy)
    ]


def _mean(rows: Sequence[Mapping[str, Any]]) -> float:
    return float(np.mean([rate(r) for r in rows])) if rows else math.nan


def _budget_lines(
    cells: Sequence[tuple[str, str]],
    floor_rows: Sequence[Mapping[str, Any]],
    budget: Sequence[Mapping[str, Any]],
    budget_preset: str,
) -> list[str]:
    """The twice-the-budget table (none without a budget preset)."""
    if not budget_preset:
        return []
    lines = [
        "",
        "## Is the search done? Twice the budget",
        "",
        f"Preset `{budget_preset}`: the same search with twice the learner "
        "steps, on the repetitions it has run; a floor that moves by 3 points "
        "or more with twice the budget was not searched enough.",
        "",
        "| task | setup | repetitions | floor mean % | twice the budget % "
        "| difference (points) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for task, setup in cells:
        more = {r["repetition"]: r for r in _test_rows(budget, task, setup, FLOOR)}
        base = {
            r["repetition"]: r
            for r in _test_rows(floor_rows, task, setup, FLOOR)
            if r["repetition"] in more
        }
        label = Setup.parse(setup).label
        if not base:
            lines.append(f"| {task} | {label} | 0 | — | — | not run yet |")
            continue
        x = _mean(list(base.values()))
        y = _mean([more[k] for k in base])
        lines.append(
            f"| {task} | {label} | {len(base)} | {_pct(x)} | {_pct(y)} "
            f"| {100 * (y - x):+.1f} |"
        )
    return lines


def confirm_page(
    floor_db: str | Path,
    db: str | Path | Sequence[str | Path],
    floor_preset: str = "floor-search",
    presets: Sequence[str] = LEARNER_PRESETS,
    reference_presets: Sequence[str] = ("reference-imitation", "reference-snapped"),
    budget_preset: str = "floor-search-x2",
    title: str = "Learners against the searched floor",
    intro: str = "",
) -> str:
    """The page: floor per cell, claim tasks, the confirmatory family's verdicts.

    ``presets`` are read from ``db`` (one database or several: each preset
    from every one that holds it); ``reference_presets`` and ``budget_preset``
    from ``floor_db`` where it has them (the imitation reference; the search
    with twice the budget); absent, their columns say so.
    """
    dbs = [db] if isinstance(db, (str, Path)) else list(db)
    floor_rows, floor_note = report_rows(floor_db, SUITE_RUNS, floor_preset)
    cells = list(SUITE_PRESETS[floor_preset].cells)
    rows: list[dict[str, Any]] = []
    notes = [floor_note] if floor_note else []
    for name in presets:
        for one in dbs:
            got, note = report_rows(one, SUITE_RUNS, name)
            rows += [r for r in got if (r["task"], r["setup"]) in cells]
            if note:
                notes.append(note)
    references: list[dict[str, Any]] = []
    for name in reference_presets:
        got, _ = report_rows(floor_db, SUITE_RUNS, name)
        references += [r for r in got if (r["task"], r["setup"]) in cells]
    budget = (
        report_rows(floor_db, SUITE_RUNS, budget_preset)[0] if budget_preset else []
    )
    plain = (*STANDARD_LEARNERS, floor_preset)
    pairs = pairings(floor_rows, rows, cells, plain)
    n_max = max((len(pr.repetitions) for pr in pairs), default=0)
    lines = [
        f"# {title}",
        "",
        f"The floor is `{FLOOR}` (preset `{floor_preset}`): CMA-ES over a "
        "memoryless, observation-only rule family with a learner's interaction "
        "budget, the best of it and the hand-written heuristics kept on training "
        "episodes, then tested on the suite's test episodes. Each learner's "
        "repetition is paired with the floor's repetition on the same episodes.",
        "",
        *([intro, ""] if intro else []),
        "## The floor and the room above it",
        "",
        "**Best known** is the best mean of every policy measured on the cell "
        "that acts in the learner's action set: the learners, the floor, the "
        "hand-written heuristics, the scripted policy snapped to the nearest "
        "action (`ceiling_discrete`) and the scripted policy imitated from the "
        f"learner's observation (`{REFERENCES[0]}`). The scripted policy with its "
        f"own velocities (`{CONTINUOUS}`) slows down and turns freely, which no "
        "action of the learner does: it is shown as a reference, not counted. "
        f"A **claim task** has at least {CLAIM_GAP:.0f} points of **room**: "
        "its best *reference* (the best of the policies above that are not "
        "learners: the floor, the heuristics, the snapped and the imitated "
        "scripted policy) that far above the floor. The learners are left out "
        "of that choice, so the confirmatory family below does not depend on "
        "the results it tests; best known, learners included, is shown beside "
        "it.",
        "",
        "| task | setup | floor mean % (repetitions) | floor kept a heuristic "
        "| scripted, own velocities % | imitation % (repetitions) "
        "| best reference | reference % | room (points) | best known "
        "| best known % | claim task |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    claim: dict[tuple[str, str], bool] = {}
    # (floor mean, the highest mean of any policy measured, continuous included)
    bounds: dict[tuple[str, str], tuple[float, float]] = {}
    for task, setup in cells:
        mine = _test_rows(floor_rows, task, setup, FLOOR)
        floor_mean = _mean(mine)
        # every policy in the learner's action set, and those of them that are
        # not learners: the claim is decided on the latter alone, so that the
        # family does not depend on the results it tests
        means: dict[str, list[float]] = defaultdict(list)
        fixed: dict[str, list[float]] = defaultdict(list)
        for r in _test_rows(rows, task, setup):
            if r["policy"] != CONTINUOUS:
                means[row_label(r, plain)].append(rate(r))
                if not is_learner(r["policy"]):
                    fixed[r["policy"]].append(rate(r))
        for r in _test_rows(references, task, setup):
            if r["policy"] != CONTINUOUS:
                means[r["policy"]].append(rate(r))
                fixed[r["policy"]].append(rate(r))
        if mine:
            means[FLOOR] = fixed[FLOOR] = [rate(r) for r in mine]
        best, best_mean = _best(means)
        ref, ref_mean = _best(fixed)
        room = round(100 * (ref_mean - floor_mean), 6)
        claim[(task, setup)] = bool(mine) and room >= CLAIM_GAP
        label = Setup.parse(setup).label
        own_mean = _mean(_test_rows([*rows, *references], task, setup, CONTINUOUS))
        top = max(best_mean, own_mean) if not math.isnan(own_mean) else best_mean
        bounds[(task, setup)] = (floor_mean, top)
        own = _pct(own_mean)
        imit = _test_rows(references, task, setup, REFERENCES[0])
        fit = _fit_accuracy(Path(floor_db).parent, imit) if imit else ""
        imitation = f"{_pct(_mean(imit))} ({len(imit)}{fit})" if imit else "not run yet"
        known = f"{best or '—'} | {_pct(best_mean)}"
        if not mine:
            lines.append(
                f"| {task} | {label} | not run yet (0) | — | {own} | {imitation} "
                f"| {ref or '—'} | {_pct(ref_mean)} | — | {known} | — |"
            )
            continue
        kept = _kept_heuristics(Path(floor_db).parent, mine)
        lines.append(
            f"| {task} | {label} | {_pct(floor_mean)} ({len(mine)}) | {kept} "
            f"| {own} | {imitation} | {ref} | {_pct(ref_mean)} | {room:+.1f} "
            f"| {known} | {'yes' if claim[(task, setup)] else 'no'} |"
        )
    lines += _budget_lines(cells, floor_rows, budget, budget_preset)
    if not pairs:
        lines += [
            "",
            "## The confirmatory family: each learner against the floor",
            "",
            "No learner of the presets read has rows on these cells yet.",
            "",
            *notes,
        ]
        return "\n".join(lines).rstrip() + "\n"
    # The family: every learner on every claim task, as its study tests it;
    # the rest (other cells, re-tests acting another way) is exploratory.
    family = [
        i
        for i, pr in enumerate(pairs)
        if claim.get((pr.task, pr.setup))
        and pr.repetitions
        and RETEST_MARK not in pr.learner
    ]
    adjusted = [math.nan] * len(pairs)
    for i, adj in zip(family, holm([pairs[i].p for i in family]), strict=True):
        adjusted[i] = adj
    lines += [
        "",
        "## The confirmatory family: each learner against the floor",
        "",
        f"One-sided exact signed-rank test of learner > floor over the paired "
        f"repetitions, Holm-adjusted over the family: the {len(family)} "
        "comparisons on claim tasks, each learner acting as its study tests it "
        "(the other rows - other cells, re-tests acting another way, marked "
        "`@` - are exploratory: their p is not adjusted and decides nothing); "
        f"**beats the floor** where the adjusted p <= {ALPHA} and "
        f"P(learner > floor) >= {MIN_IMPROVEMENT}. With {n_max} paired "
        f"repetitions the smallest attainable p is "
        f"{min_signed_rank_p(n_max):.2g}, "
        f"{min(1.0, len(family) * min_signed_rank_p(n_max)):.2g} after Holm over "
        f"the family. Normalised: (learner mean − floor "
        "mean) / (best mean − floor mean) over the paired repetitions, the best "
        "being the highest mean of any policy measured on the cell, the "
        "scripted policy's own velocities included: a bound nothing measured "
        "exceeds (0 at the floor).",
        "",
        "| task | setup | learner | pairs | learner IQM % [95% CI] | learner mean % "
        "| floor mean % | normalised | P(learner > floor) | p | Holm p | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for pr, adj in zip(pairs, adjusted, strict=True):
        if not pr.repetitions:
            lines.append(
                f"| {pr.task} | {Setup.parse(pr.setup).label} | {pr.learner} | 0 "
                "| — | — | — | — | — | — | — | no paired repetition yet |"
            )
            continue
        lr, fr = list(pr.learner_rates), list(pr.floor_rates)
        # over the paired repetitions, the bound at least their own means
        top = max(
            bounds[(pr.task, pr.setup)][1], float(np.mean(lr)), float(np.mean(fr))
        )
        improvement = pr.improvement
        if not math.isnan(adj) and adj <= ALPHA and improvement >= MIN_IMPROVEMENT:
            verdict = "**beats the floor**"
        elif np.mean(lr) < np.mean(fr):
            verdict = "below the floor"
        else:
            verdict = "not shown"
        if not claim.get((pr.task, pr.setup), False):
            verdict += " (not a claim task: exploratory)"
        elif RETEST_MARK in pr.learner:
            verdict += " (a re-test: exploratory)"
        lines.append(
            f"| {pr.task} | {Setup.parse(pr.setup).label} | {pr.learner} "
            f"| {len(pr.repetitions)} | {100 * iqm(lr):.1f}{_ci(lr)} "
            f"| {_pct(float(np.mean(lr)))} | {_pct(float(np.mean(fr)))} "
            f"| {_normalised(float(np.mean(lr)), float(np.mean(fr)), top)} "
            f"| {improvement:.2f} | {pr.p:.3g} "
            f"| {'—' if math.isnan(adj) else f'{adj:.3g}'} | {verdict} |"
        )
    lines.append("")
    lines += notes
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write (and print) the confirmatory page."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines confirm",
        description="Learners against the searched floor, repetition by repetition.",
    )
    parser.add_argument("--floor-db", required=True, help="the floor search's rows")
    parser.add_argument(
        "--db", required=True, nargs="+", help="the learners' rows (one or more)"
    )
    parser.add_argument("--floor-preset", default="floor-search")
    parser.add_argument(
        "--presets",
        nargs="+",
        default=list(LEARNER_PRESETS),
        help="the presets of --db whose learners and comparison policies are read",
    )
    parser.add_argument(
        "--reference-presets",
        nargs="*",
        default=["reference-imitation", "reference-snapped"],
        help="presets of --floor-db holding the references (imitated, snapped)",
    )
    parser.add_argument(
        "--budget-preset",
        default="floor-search-x2",
        help="the same search with more budget, in --floor-db (its repetitions "
        "so far; '' for none)",
    )
    parser.add_argument("--title", default="Learners against the searched floor")
    parser.add_argument("--intro", default="", help="a paragraph after the first")
    parser.add_argument("--out", default="", help="write the page here (Markdown)")
    args = parser.parse_args(argv)
    text = confirm_page(
        args.floor_db,
        args.db,
        args.floor_preset,
        presets=args.presets,
        reference_presets=args.reference_presets,
        budget_preset=args.budget_preset,
        title=args.title,
        intro=args.intro,
    )
    if args.out:

        def write(tmp: str) -> None:
            Path(tmp).write_text(text)

        atomic_write(Path(args.out), write)
    print(text)
    return 0
