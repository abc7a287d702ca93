"""A learner's ablation: a variant preset against its base, repetition by repetition.

An ablation preset changes one thing of a base preset's learner (a
hyperparameter) and keeps its cells, repetitions and seeds, so that its
repetition r was trained from the base's training seed r and tested on the
base's test episodes of repetition r (neither seed depends on the preset's
name). Each (task, setup, split, learner) line of the variant is compared with
the same line of the base, paired by repetition, over the repetitions both
have (a base with more repetitions than its variant so far is cut to the
variant's). Only the learners the variant changes are compared: a re-test's
PPO (its other rows are copies), an ablation preset's own ``learners``:

- the mean and the IQM [95 % CI] of each (stratified bootstrap, as on the
  results pages);
- **wins**, the repetitions where the variant is ahead of its pair, and
  **P(variant > base)**, the (unpaired) probability of improvement, with its
  interval;
- **p**: the exact *two-sided* Wilcoxon signed-rank test of the paired
  differences (an ablation asks whether the change matters, either way), and
  **Holm p** over the table's comparisons;
- for an ablation preset, the machines each side's learners trained on (from
  their checkpoints): training is the same bit for bit only on one kind of
  CPU, so a pair trained on two kinds shares its seed and test episodes only.

Command::

    python -m baselines ablation --db DB --base suite --variant NAME
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.common import Setup, atomic_write
from baselines.engine.results import report_rows
from baselines.scoring.stats import (
    ALPHA,
    holm,
    min_signed_rank_p,
    probability_of_improvement,
    probability_of_improvement_ci,
    signed_rank_p,
)
from baselines.studies.suite.presets import LEARNERS, SUITE_PRESETS
from baselines.studies.suite.report import Line, lines_of
from baselines.studies.suite.retest import RETEST_MARK, retested_of
from baselines.studies.suite.study import SUITE_RUNS


@dataclass(frozen=True)
class Ablation:
    """One learner line of the variant against the same line of the base."""

    base: Line
    variant: Line
    repetitions: tuple[int, ...]  # the repetitions both have
    poi: float
    poi_ci: tuple[float, float]
    p: float
    wins: float  # repetitions where the variant is ahead (a tie counts one half)
    holm_p: float = math.nan


def _only(line: Line, reps: Sequence[int]) -> Line:
    return Line(
        line.task,
        line.setup,
        line.split,
        line.policy,
        {r: line.scores[r] for r in reps},
        line.episodes,
        {r: line.ends[r] for r in reps if r in line.ends},
    )


def changed_learners(variant: str) -> tuple[str, ...]:
    """The learners a variant preset changes: a re-test's one, else its own."""
    if RETEST_MARK in variant:
        return (retested_of(variant),)
    preset = SUITE_PRESETS.get(variant)
    return preset.learners if preset else LEARNERS


def ablations(db: str | Path, base: str, variant: str) -> list[Ablation]:
    """Every changed learner line the two presets share, compared, Holm-adjusted.

    A re-test copies its other policies' rows unchanged, so only the lines of
    the learner it re-tested are compared; of an ablation preset, its own
    learners' (its ``learners``).
    """
    rows_b, _ = report_rows(db, SUITE_RUNS, base)
    rows_v, _ = report_rows(db, SUITE_RUNS, variant)
    lines_b, lines_v = lines_of(rows_b), lines_of(rows_v)
    changed = changed_learners(variant)
    out = []
    for key, v in sorted(lines_v.items()):
        b = lines_b.get(key)
        if key[3] not in changed or b is None:
            continue
        reps = tuple(sorted(set(v.scores) & set(b.scores)))
        if not reps:
            continue
        x = np.array([v.scores[r] for r in reps])
        y = np.array([b.scores[r] for r in reps])
        out.append(
            Ablation(  # both lines over the repetitions they share only
                base=_only(b, reps),
                variant=_only(v, reps),
                repetitions=reps,
                poi=probability_of_improvement(x, y),
                poi_ci=probability_of_improvement_ci(x, y),
                p=signed_rank_p(x - y, "two-sided"),
                wins=float(np.sum(x > y) + 0.5 * np.sum(x == y)),
            )
        )
    adjusted = holm([a.p for a in out])
    return [
        Ablation(**{**a.__dict__, "holm_p": h})
        for a, h in zip(out, adjusted, strict=True)
    ]


def training_machines(
    db: str | Path, preset: str, found: Sequence[Ablation]
) -> dict[str, int]:
    """How many of ``preset``'s learners ``found`` compares trained on which machine.

    Read from the kept checkpoints (next to ``db``, as the rows name them): the
    CPU, torch's CPU capability and torch version a checkpoint records
    (``machine``), the machine that trained it again bit for bit
    (``reproduced_on``), or "not recorded" (kept before checkpoints recorded
    it); a learner row without a file counts as "no checkpoint".
    """
    compared = {
        (a.variant.task, a.variant.setup, a.variant.policy, rep)
        for a in found
        for rep in a.repetitions
    }
    rows, _ = report_rows(db, SUITE_RUNS, preset)
    learners = {
        (r["task"], r["setup"], r["policy"], r["repetition"]): r["checkpoint"]
        for r in rows
        if (r["task"], r["setup"], r["policy"], r["repetition"]) in compared
    }  # one learner per key, whatever splits it was tested on
    files = sorted({f for f in learners.values() if f})
    counts = Counter(_machine_label(Path(db).parent / rel) for rel in files)
    counts["no checkpoint"] += sum(1 for f in learners.values() if not f)
    return {label: n for label, n in sorted(counts.items()) if n}


def _machine_label(path: Path) -> str:
    """Where a kept checkpoint says it trained (CPU, torch's CPU capability, torch)."""
    from baselines.learners.nets import load_checkpoint
    from baselines.learners.training import machine_label

    if not path.is_file():
        return "checkpoint not there"
    try:
        ckpt = load_checkpoint(path)
    except ValueError:
        return "checkpoint unreadable"
    for key, prefix in (("machine", ""), ("reproduced_on", "reproduced on ")):
        record = ckpt.get(key)
        if isinstance(record, dict) and record:
            return prefix + machine_label(record)
    return "not recorded"


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def ablation_page(
    base: str,
    variant: str,
    found: Sequence[Ablation],
    machines: dict[str, dict[str, int]] | None = None,
) -> str:
    """The Markdown table of an ablation, with each repetition's pair.

    ``machines``: preset -> :func:`training_machines`, for an ablation preset
    (a re-test tests the base's own learners, so it has none).
    """
    n_min = min(len(a.repetitions) for a in found)
    episodes = sorted({a.variant.episodes for a in found})
    lines = [
        f"# Ablation: `{variant}` against `{base}`",
        "",
        "Success % over repetitions (each on its "
        f"{', '.join(map(str, episodes))} paired test episodes); repetition r "
        "of both was trained from the same seed and tested on the same "
        "episodes. Wins: repetitions where the variant is ahead of its pair "
        "(a tie counts one half). P(variant > base): the probability of "
        "improvement of Agarwal et al. (2021), which compares every repetition "
        "with every other (unpaired). p: exact two-sided signed-rank test of "
        f"the paired differences; Holm p over the table's {len(found)} "
        f"comparisons; * = Holm p <= {ALPHA}.",
        "",
    ]
    if min_signed_rank_p(n_min, "two-sided") > ALPHA:
        lines += [
            f"**Preliminary**: with {n_min} paired repetitions the smallest "
            f"attainable p is {min_signed_rank_p(n_min, 'two-sided'):.4g}, so no "
            "difference on this page can be significant yet.",
            "",
        ]
    lines += [
        "| task | setup | split | learner | repetitions | wins | base mean "
        "| variant mean | base IQM [95% CI] | variant IQM [95% CI] "
        "| P(variant > base) | p | Holm p |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "| --- |",
    ]
    for a in found:
        b, v = a.base, a.variant
        (blo, bhi), (vlo, vhi) = b.ci, v.ci
        lo, hi = a.poi_ci
        star = " *" if a.holm_p <= ALPHA else ""
        lines.append(
            f"| {v.task} | {Setup.parse(v.setup).label} | {v.split} | {v.policy} "
            f"| {len(a.repetitions)} | {a.wins:g} | {_pct(b.mean)} | {_pct(v.mean)} "
            f"| {_pct(b.iqm)} [{_pct(blo)}, {_pct(bhi)}] "
            f"| {_pct(v.iqm)} [{_pct(vlo)}, {_pct(vhi)}] "
            f"| {a.poi:.3f} [{lo:.3f}, {hi:.3f}] | {a.p:.4f} | {a.holm_p:.4f}{star} |"
        )
    if machines:
        sides = "; ".join(
            f"`{preset}`: "
            + ", ".join(f"{label} ({n})" for label, n in machines[preset].items())
            for preset in (base, variant)
            if preset in machines
        )
        lines += [
            "",
            f"Trained on (the kept learners' checkpoints): {sides}. Training "
            "is the same bit for bit only on one kind of CPU: where the two "
            "sides trained on other or unrecorded machines, a pair shares its "
            "seed and its test episodes but not its training's arithmetic, and "
            "the pairing helps less.",
        ]
    lines += ["", "Per repetition (base → variant):", ""]
    for a in found:
        pairs = ", ".join(
            f"r{r} {a.base.scores[r]:.3f} → {a.variant.scores[r]:.3f}"
            for r in a.repetitions
        )
        lines.append(
            f"- {a.variant.task} {Setup.parse(a.variant.setup).label} "
            f"{a.variant.split} {a.variant.policy}: {pairs}"
        )
    return "\n".join(lines) + "\n"


def report_ablation(
    db: str | Path, base: str, variant: str, out: str | Path | None = None
) -> str:
    """The ablation page; written (atomically) to ``out`` when given."""
    found = ablations(db, base, variant)
    if not found:
        return f"no learner line of {variant!r} pairs with one of {base!r}"
    machines = None
    if RETEST_MARK not in variant:
        machines = {p: training_machines(db, p, found) for p in (base, variant)}
    text = ablation_page(base, variant, found, machines)
    if out is not None:
        atomic_write(Path(out), lambda tmp: Path(tmp).write_text(text))
    return text
