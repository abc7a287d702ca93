"""Training curves of a preset's kept learners, beside how each one tested.

Every learner the suite trains is kept, and (from segswarm 0.2 on) its
checkpoint carries its own training curve (``ckpt["curves"]``, logged by
:class:`baselines.common.MetricLogger`): the success rate of the training
episodes per collector batch or PPO iteration, PPO's policy entropy,
Double DQN's loss. :func:`report_curves` reads a preset's learner rows, loads
their checkpoints, and writes per (task, setup, learner)

- a table, one line per repetition: its test success (the row's), the
  training success at the end (the mean of the curve's last tenth of points),
  its peak (the highest trailing mean of :data:`WINDOW` points) and the
  frame of that peak, and, for PPO, the entropy at the end (its last tenth's
  mean; the largest possible is log of the action count);
- a figure of the smoothed curves, each repetition coloured by its test
  success.

It answers *when* a repetition that tested badly went wrong: whether training
success ever rose and then fell (a collapse) or never rose. It makes no
claim: it describes the repetitions. Learners kept before curves were stored
are listed as such; :func:`backfill` gives them their curves by training them
again from the configs they recorded (training is deterministic on one
machine), storing the curve only where the new weights equal the kept ones
bit for bit. Commands::

    python -m baselines curves --db DB --preset suite-rest --out DIR
    python -m baselines curves --db DB --preset suite --task paper \
        --backfill --out DIR
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import Setup, atomic_write
from baselines.engine.results import report_rows
from baselines.figures import pyplot, save_figure
from baselines.learners import for_checkpoint, is_learner
from baselines.learners.nets import (
    load_checkpoint,
    save_checkpoint,
)
from baselines.learners.training import machine, machine_label
from baselines.studies.suite.study import SUITE_RUNS

#: Points of the trailing mean that finds a curve's peak.
WINDOW = 5
SUCCESS = "train/success_rate"
ENTROPY = "train/entropy"


@dataclass(frozen=True)
class Run:
    """One kept learner: its row's test success and its training curves."""

    task: str
    setup: str
    policy: str
    repetition: int
    test_success: float
    curves: dict[str, list[list[float]]]  # empty: kept without curves
    n_actions: int = 0
    found: bool = True  # False: the row's checkpoint file is not there


def trailing_mean(values: Sequence[float], window: int = WINDOW) -> np.ndarray:
    """Point i's mean of points max(0, i - window + 1) .. i.

    Each window is summed on its own, so equal windows give equal means.
    """
    x = np.asarray(values, dtype=float)
    return np.array([x[max(0, i - window + 1) : i + 1].mean() for i in range(len(x))])


def late_mean(values: Sequence[float]) -> float:
    """The mean of a curve's last tenth of points (at least one point)."""
    x = np.asarray(values, dtype=float)
    k = max(1, len(x) // 10)
    return float(x[-k:].mean())


def peak(steps: Sequence[float], values: Sequence[float]) -> tuple[float, int]:
    """The highest trailing mean of a curve and the frame it is first reached at.

    Only whole windows of :data:`WINDOW` points count (the whole curve, if it
    is shorter), so one lucky early batch is not a peak.
    """
    m = trailing_mean(values)
    first = min(WINDOW, len(m)) - 1
    i = first + int(np.argmax(m[first:]))
    return float(m[i]), int(steps[i])


def runs_of(db: str | Path, preset: str, folder: str | Path | None = None) -> list[Run]:
    """The kept learners of ``preset``'s valid test rows, with their curves.

    A row's checkpoint path starts at ``folder`` (default: the database's
    folder); a row without one, or whose file is not there, is a run with
    ``found=False``.

    Raises:
        ValueError: The preset has no valid learner row in ``db``.
    """
    rows, _ = report_rows(db, SUITE_RUNS, preset)
    rows = [r for r in rows if is_learner(r["policy"]) and r["split"] == "test"]
    if not rows:
        raise ValueError(f"no valid learner rows of preset {preset!r} in {db}")
    base = Path(folder) if folder is not None else Path(db).parent
    out = []
    for r in sorted(
        rows, key=lambda r: (r["task"], r["setup"], r["policy"], r["repetition"])
    ):
        path = base / r["checkpoint"] if r["checkpoint"] else None
        found = path is not None and path.is_file()
        ckpt = load_checkpoint(path) if found and path else {}
        out.append(
            Run(
                task=r["task"],
                setup=r["setup"],
                policy=r["policy"],
                repetition=int(r["repetition"]),
                test_success=r["success"] / r["episodes"],
                curves=ckpt.get("curves") or {},
                n_actions=int(ckpt.get("n_actions", 0)),
                found=found,
            )
        )
    return out


def retrain(ckpt: dict[str, Any]) -> dict[str, Any]:
    """Train a kept learner again from the config its checkpoint recorded."""
    cfg: dict[str, Any] = {
        **ckpt["config"],
        "out": "",
        "progress": False,
        "tensorboard": False,
    }
    learner = for_checkpoint(ckpt)  # a ValueError naming format and algo
    return learner.train(learner.restore_config(cfg))


def same_weights(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two checkpoints hold bit-for-bit the same network weights."""
    import torch

    keys = [k for k in a if k.endswith("state_dict")]
    return bool(keys) and all(
        a[k].keys() == b.get(k, {}).keys()
        and all(torch.equal(a[k][n], b[k][n]) for n in a[k])
        for k in keys
    )


def backfill(
    db: str | Path,
    preset: str,
    tasks: Sequence[str] = (),
    policies: Sequence[str] = (),
    folder: str | Path | None = None,
    progress: bool = True,
) -> dict[str, bool]:
    """Give ``preset``'s learners kept without curves their training curves.

    Each learner (of ``tasks`` and ``policies``; empty: all) is
    trained again from its recorded config; the curve is written into its
    checkpoint (atomically) only if the new weights equal the kept ones, with
    the machine that reproduced them (``reproduced_on``, as
    :func:`~baselines.learners.training.machine` records it).

    Returns:
        ``checkpoint path -> whether the weights matched`` for every learner
        trained again (those with curves already are skipped).
    """
    rows, _ = report_rows(db, SUITE_RUNS, preset)
    base = Path(folder) if folder is not None else Path(db).parent
    paths = sorted(
        {
            r["checkpoint"]
            for r in rows
            if is_learner(r["policy"])
            and (not policies or r["policy"] in policies)
            and r["checkpoint"]
            and (not tasks or r["task"] in tasks)
        }
    )
    done: dict[str, bool] = {}
    for rel in paths:
        path = base / rel
        if not path.is_file():
            if progress:
                print(f"{rel}: not there, skipped", flush=True)
            continue
        ckpt = load_checkpoint(path)
        if ckpt.get("curves"):
            continue
        again = retrain(ckpt)
        done[rel] = same_weights(ckpt, again)
        if done[rel]:
            # Where it first trained is unknown; where it trains bit for bit is.
            save_checkpoint(
                {**ckpt, "curves": again["curves"], "reproduced_on": machine()}, path
            )
        if progress:
            verdict = "curve stored"
            if not done[rel]:
                trained = machine_label(ckpt.get("machine"))
                here = machine_label(machine())
                verdict = (
                    f"weights differ: not stored (trained on: {trained}; here: {here})"
                )
            print(f"{rel}: trained again, {verdict}", flush=True)
    return done


def _groups(runs: Sequence[Run]) -> dict[tuple[str, str, str], list[Run]]:
    groups: dict[tuple[str, str, str], list[Run]] = {}
    for run in runs:
        groups.setdefault((run.task, run.setup, run.policy), []).append(run)
    return groups


def curves_page(preset: str, runs: Sequence[Run]) -> str:
    """The Markdown page of :func:`runs_of`'s runs."""
    lines = [
        f"# Training curves of the kept learners: preset `{preset}`",
        "",
        "One line per repetition (training). *Test*: its success on the row's "
        "test episodes. *End of training*: the training episodes' success over "
        "the curve's last tenth of points. *Peak*: the highest trailing mean of "
        f"{WINDOW} points, and the frame it is first reached at. *Entropy at end*: "
        "PPO's policy entropy over the last tenth (at most log of the action "
        "count). These describe repetitions; they test nothing.",
    ]
    for (task, setup, policy), group in _groups(runs).items():
        kept = [r for r in group if SUCCESS in r.curves]
        label = Setup.parse(setup).label
        lines += ["", f"## {task} {label}, {policy}"]
        absent = [r.repetition for r in group if not r.found]
        bare = [r.repetition for r in group if r.found and SUCCESS not in r.curves]
        if absent:
            lines += ["", f"Checkpoint missing: repetitions {_reps(absent)}."]
        if bare:
            lines += [
                "",
                "Kept without a training curve (trained before curves were "
                f"stored): repetitions {_reps(bare)}.",
            ]
        if not kept:
            continue
        lines.append("")
        ppo = any(ENTROPY in r.curves for r in kept)
        head = [
            "repetition",
            "test success %",
            "end of training %",
            "peak %",
            "peak at frame",
        ]
        if ppo:
            head.append(f"entropy at end (max {np.log(max(kept[0].n_actions, 1)):.2f})")
        lines += ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for r in kept:
            steps, values = r.curves[SUCCESS]
            top, at = peak(steps, values)
            cells = [
                str(r.repetition),
                f"{100 * r.test_success:.1f}",
                f"{100 * late_mean(values):.1f}",
                f"{100 * top:.1f}",
                f"{at:,}",
            ]
            if ppo:
                ent = r.curves.get(ENTROPY)
                cells.append(f"{late_mean(ent[1]):.3f}" if ent else "—")
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", f"![curves]({_figure_name(task, setup, policy)})"]
    return "\n".join(lines) + "\n"


def _reps(reps: Sequence[int]) -> str:
    return ", ".join(map(str, reps))


def _figure_name(task: str, setup: str, policy: str) -> str:
    return f"{task}-{setup}-{policy}-curves.png"


def plot_curves(runs: Sequence[Run], out: Path) -> list[Path]:
    """One figure per (task, setup, learner): smoothed success (and entropy)."""
    plt = pyplot()
    cmap = plt.get_cmap("viridis")
    paths = []
    for (task, setup, policy), group in _groups(runs).items():
        kept = [r for r in group if SUCCESS in r.curves]
        if not kept:
            continue
        names = [SUCCESS] + [ENTROPY] * any(ENTROPY in r.curves for r in kept)
        fig, axes = plt.subplots(
            1, len(names), figsize=(4.2 * len(names), 3.0), squeeze=False
        )
        for ax, name in zip(axes[0], names, strict=True):
            for r in kept:
                if name not in r.curves:
                    continue
                steps, values = r.curves[name]
                ax.plot(
                    steps,
                    trailing_mean(values) * (100 if name == SUCCESS else 1),
                    color=cmap(r.test_success),
                    lw=1,
                    label=f"r{r.repetition}: {100 * r.test_success:.0f} %",
                )
            ax.set_xlabel("training frames")
            ax.set_ylabel("training success %" if name == SUCCESS else "policy entropy")
        axes[0][0].legend(fontsize=5, ncol=2, title="test success", title_fontsize=6)
        fig.suptitle(f"{task} {Setup.parse(setup).label}, {policy}", fontsize=9)
        fig.tight_layout()
        paths.append(save_figure(fig, out / _figure_name(task, setup, policy), dpi=110))
    return paths


def report_curves(
    db: str | Path, preset: str, out: str | Path, folder: str | Path | None = None
) -> str:
    """Write ``OUT/<preset>.md`` and its figures; return the page."""
    out = Path(out)
    runs = runs_of(db, preset, folder)
    page = curves_page(preset, runs)
    plot_curves(runs, out)
    atomic_write(out / f"{preset}.md", lambda tmp: Path(tmp).write_text(page))
    return page
