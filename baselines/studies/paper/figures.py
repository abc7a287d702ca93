"""Figures of the single-learner study (paper Fig. 3-7 style), from its cells.

:func:`plot_all` draws, from :func:`baselines.studies.paper.cells.aggregate`'s cells,
the Fixed / Extrapolation bars per training setup beside the heuristics, local
against global sensing, the failure breakdown and the explored states; the
tables are :mod:`baselines.studies.paper.report`'s.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import Setup
from baselines.figures import pyplot, save_figure
from baselines.scoring.outcomes import FAILURE_COLUMNS
from baselines.studies.paper.cells import (
    Cell,
    setup_label,
    shown_failures,
    sorted_setups,
)
from baselines.studies.paper.study import NO_TRAINING, learner_of


def _bars(
    ax: Any, xs: np.ndarray, width: float, cs: list[Cell | None], **kw: Any
) -> None:
    rates = np.array([c.rate if c else np.nan for c in cs])
    lo = np.array([c.ci[0] if c else np.nan for c in cs])
    hi = np.array([c.ci[1] if c else np.nan for c in cs])
    ax.bar(xs, 100 * rates, width, **kw)
    ax.errorbar(
        xs,
        100 * rates,
        yerr=100 * np.clip([rates - lo, hi - rates], 0, None),
        fmt="none",
        ecolor="black",
        capsize=2,
        lw=0.8,
    )


def plot_all(
    cells: dict[tuple[str, str, str, str], Cell], out: str | Path
) -> list[Path]:
    """Write the paper-style figures as PNG into ``out``; return their paths."""
    learner = learner_of(cells)
    failures = shown_failures(cells)
    plt = pyplot()

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    trains = sorted_setups(k[0] for k in cells if k[3] == learner)

    # Fig. 3-5: Fixed / Extrapolation pairs per training setup, heuristics beside.
    for train in trains:
        tests = sorted_setups(
            k[1] for k in cells if k[0] == train and k[3] == learner and k[2] == "local"
        )
        fig, ax = plt.subplots(figsize=(1.4 + 1.1 * len(tests), 3.2))
        xs = np.arange(len(tests))
        series = [
            ("Fixed", [cells.get((t, t, "local", learner)) for t in tests], "tab:blue"),
            (
                "Extrapolation",
                # The learner on its own setup is the Fixed bar, not drawn twice.
                [
                    None if t == train else cells.get((train, t, "local", learner))
                    for t in tests
                ],
                "tab:red",
            ),
            (
                "goal heuristic",
                [cells.get((NO_TRAINING, t, "local", "goal")) for t in tests],
                "0.6",
            ),
            (
                "follow heuristic",
                [cells.get((NO_TRAINING, t, "local", "follow")) for t in tests],
                "0.8",
            ),
        ]
        series = [s for s in series if any(c is not None for c in s[1])]
        w = 0.8 / len(series)
        for i, (name, cs, color) in enumerate(series):
            off = (i - (len(series) - 1) / 2) * w
            _bars(ax, xs + off, w, cs, label=name, color=color)
        ax.set_xticks(xs, [setup_label(t) for t in tests])
        ax.set_ylim(0, 105)
        ax.set_ylabel("success rate (%)")
        ax.set_title(f"trained on {setup_label(train)} (local sense), 99% Wilson CI")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.tight_layout()
        paths.append(out / f"fixed_vs_extrapolation_{train}.png")
        save_figure(fig, paths[-1])

    # Fig. 6: local vs global sense at test time.
    lg = [t for t in trains if any(k[0] == t and k[2] == "global" for k in cells)]
    if lg:
        fig, axes = plt.subplots(
            1, len(lg), figsize=(4.5 * len(lg), 3.2), squeeze=False
        )
        for ax, train in zip(axes[0], lg, strict=True):
            tests = sorted_setups(
                k[1] for k in cells if k[0] == train and k[3] == learner
            )
            xs = np.arange(len(tests))
            for i, (sensing, color) in enumerate(
                (("local", "tab:orange"), ("global", "tab:green"))
            ):
                cs = [cells.get((train, t, sensing, learner)) for t in tests]
                _bars(ax, xs + (i - 0.5) * 0.4, 0.4, cs, label=sensing, color=color)
            ax.set_xticks(xs, [setup_label(t) for t in tests])
            ax.set_ylim(0, 105)
            ax.set_title(f"trained on {setup_label(train)}")
            ax.set_ylabel("success rate (%)")
            ax.legend(fontsize=7)
        fig.tight_layout()
        paths.append(out / "local_vs_global.png")
        save_figure(fig, paths[-1])

    # Fig. 8a-b: failure causes of the learners (local sensing, Fixed and
    # Extrapolation pooled) vs the test setup's robots per group and groups.
    learners = [
        c for c in cells.values() if c.policy == learner and c.sensing == "local"
    ]
    if learners:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
        for ax, attr, xlabel in (
            (axes[0], "robots", "robots per group at test"),
            (axes[1], "groups", "groups at test"),
        ):
            pooled: dict[int, dict[str, int]] = defaultdict(lambda: defaultdict(int))
            for c in learners:
                v = getattr(Setup.parse(c.test), attr)
                pooled[v]["episodes"] += c.episodes
                for f in FAILURE_COLUMNS:
                    pooled[v][f] += c.counts[f]
            xs_v = sorted(pooled)
            xs = np.arange(len(xs_v))
            # Only the failure kinds that occurred: no empty legend entries.
            kinds = [f for f in failures if any(pooled[v][f] for v in xs_v)]
            w = 0.8 / max(len(kinds), 1)
            for i, f in enumerate(kinds):
                rates = [100 * pooled[v][f] / pooled[v]["episodes"] for v in xs_v]
                ax.bar(xs + (i - (len(kinds) - 1) / 2) * w, rates, w, label=f)
            ax.set_xticks(xs, [str(v) for v in xs_v])
            ax.set_xlabel(xlabel)
            ax.set_ylabel("failure rate (%)")
            if kinds:
                ax.legend(fontsize=7)
            else:
                ax.text(0.5, 0.5, "no failures", ha="center", transform=ax.transAxes)
        fig.suptitle(
            "Failure causes of the learners (local sensing, Fixed and "
            "Extrapolation pooled)",
            fontsize=10,
        )
        fig.tight_layout()
        paths.append(out / "failures.png")
        save_figure(fig, paths[-1])

        # Fig. 8c-d: explored states of the learners vs their training setup.
        explored: dict[str, list[int]] = {}
        for c in learners:
            if c.explored:
                explored.setdefault(c.train, list(c.explored))
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
        for ax, attr, other, xlabel in (
            (axes[0], "robots", "groups", "robots per group in training"),
            (axes[1], "groups", "robots", "groups in training"),
        ):
            lines: dict[int, list[tuple[int, float]]] = defaultdict(list)
            for train, values in explored.items():
                s = Setup.parse(train)
                lines[getattr(s, other)].append(
                    (getattr(s, attr), float(np.mean(values)))
                )
            for key in sorted(lines):
                pts = sorted(lines[key])
                ax.plot(
                    [p[0] for p in pts],
                    [p[1] for p in pts],
                    "o-",
                    label=_count(key, other)
                    + (" per group" if other == "robots" else ""),
                )
            _integer_axis(ax, {p[0] for pts in lines.values() for p in pts})
            ax.set_xlabel(xlabel)
            ax.set_ylabel("explored states (distinct obs)")
            if lines:
                ax.legend(fontsize=7)
        fig.suptitle(
            "Explored states of the learners vs their training setup", fontsize=10
        )
        fig.tight_layout()
        paths.append(out / "explored_states.png")
        save_figure(fig, paths[-1])
    return paths


def _count(n: int, noun: str) -> str:
    """``"1 group"``, ``"3 groups"`` (``noun`` is the plural)."""
    return f"{n} {noun[:-1] if n == 1 and noun.endswith('s') else noun}"


def _integer_axis(ax: Any, values: set[int]) -> None:
    """Ticks at exactly the integer x values; a lone value gets a unit margin."""
    if not values:
        return
    vs = sorted(values)
    ax.set_xticks(vs, [str(v) for v in vs])
    if len(vs) == 1:
        ax.set_xlim(vs[0] - 1, vs[0] + 1)
    else:
        pad = 0.1 * (vs[-1] - vs[0])
        ax.set_xlim(vs[0] - pad, vs[-1] + pad)
