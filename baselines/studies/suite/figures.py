"""Figures of the task-suite pages (:mod:`baselines.studies.suite.report`), per task.

Two figures per task, one panel per (setup, split) cell: the IQM of each
policy's repetitions with its 95 % stratified-bootstrap interval (learners in
blue, the floor family and the ceiling in grey), and the performance profiles
(the fraction of repetitions whose success rate exceeds each threshold).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from baselines.common import Setup
from baselines.figures import pyplot, save_figure
from baselines.scoring.stats import performance_profile
from baselines.studies.suite.presets import LEARNERS

if TYPE_CHECKING:
    from baselines.studies.suite.report import Cell


def plot_task(task: str, cells: Sequence[Cell], out: Path) -> list[Path]:
    """IQM with 95 % intervals, and performance profiles, of one task's cells."""
    plt = pyplot()
    paths = []
    fig, axes = plt.subplots(
        1, len(cells), figsize=(3.6 * len(cells), 3.0), squeeze=False
    )
    for ax, cell in zip(axes[0], cells, strict=True):
        ys = np.arange(len(cell.lines))
        for y, ln in zip(ys, cell.lines, strict=True):
            lo, hi = ln.ci
            ax.errorbar(
                100 * ln.iqm,
                y,
                xerr=[[100 * (ln.iqm - lo)], [100 * (hi - ln.iqm)]],
                fmt="o",
                color="tab:blue" if ln.policy in LEARNERS else "0.4",
                capsize=3,
            )
        ax.set_yticks(ys, [ln.policy for ln in cell.lines])
        ax.set_xlim(-2, 102)
        ax.set_xlabel("IQM success % (95% CI)")
        ax.set_title(f"{Setup.parse(cell.setup).label}, {cell.split}", fontsize=9)
    fig.tight_layout()
    paths.append(save_figure(fig, out / f"{task}-iqm.png", dpi=110))

    taus = np.linspace(0, 1, 101)
    fig, axes = plt.subplots(
        1, len(cells), figsize=(3.6 * len(cells), 3.0), squeeze=False
    )
    for ax, cell in zip(axes[0], cells, strict=True):
        for ln in cell.lines:
            style = "-" if ln.policy in LEARNERS else "--"
            ax.step(
                100 * taus,
                performance_profile(ln.values, taus),
                style,
                where="post",
                label=ln.policy,
            )
        ax.set_xlabel("success % threshold τ")
        ax.set_ylabel("fraction of repetitions > τ")
        ax.set_title(f"{Setup.parse(cell.setup).label}, {cell.split}", fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    paths.append(save_figure(fig, out / f"{task}-profiles.png", dpi=110))
    return paths
