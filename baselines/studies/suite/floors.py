r"""Floors and ceilings of the task suite (:mod:`segswarm.tasks`), per task and setup.

For every (task, setup) *cell* the same seeded episodes (seed, seed + 1, ...)
are given to

* each heuristic of the floor family (:data:`baselines.scoring.heuristics.HEURISTICS`,
  those applicable to the task's action set and observation): the **floor** is
  the best of them;
* the scripted policy driving the learner's seat (:mod:`baselines.scoring.ceiling`):
  the **ceiling**, commanded directly, and ``ceiling_discrete``, snapped to the
  task's actions.

Scores are measured on the task's scoring split (``split="test"``). A
learner's normalised score is (success - floor) / (ceiling - floor)
(:func:`segswarm.tasks.normalised_score`).

The commands over them are in :mod:`baselines.studies.suite.cli`
(``python -m baselines floors|table|store``). ``floors`` writes ``DIR/floors.json``
after every cell and skips cells already there (so it resumes); ``store`` writes the
floors and ceilings into the
package's ``segswarm/task_scores.json``, which :data:`segswarm.tasks.TASKS`
reads.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from baselines.common import Setup, atomic_write, derive_seed
from baselines.engine.results import env_version, report_rows
from baselines.scoring.ceiling import evaluate_ceiling
from baselines.scoring.evaluate import EpisodeRecord, evaluate
from baselines.scoring.heuristics import HEURISTICS, applicable, make_heuristic
from baselines.scoring.outcomes import outcome_counts, parse_outcomes
from baselines.studies.suite.presets import CEILINGS, SuitePreset
from baselines.studies.suite.study import SUITE_RUNS
from segswarm.tasks import (
    TASKS,
    Task,
    get_task,
    normalised_score,
    parse_setup,
)

FIRST_SEED = 1000


def _summary(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    codes = [r.outcome for r in records]
    counts = outcome_counts(codes)
    n = len(records)
    return {
        "success": counts["success"] / n if n else float("nan"),
        "outcomes": counts,
        "mean_steps": sum(r.steps for r in records) / max(n, 1),
        "codes": codes,
    }


def measure_cell(
    task: str | Task,
    setup: str,
    episodes: int,
    seed: int = FIRST_SEED,
    policies: Iterable[str] = (*HEURISTICS, *CEILINGS),
) -> dict[str, Any]:
    """Every floor heuristic and the ceilings on one task's setup, paired seeds.

    ``task`` is a registered name or a :class:`~segswarm.tasks.Task` (one being
    designed, say); its scoring split's fields make the env.
    """
    if isinstance(task, str):
        task = get_task(task)
    task_name = task.name
    cfg = task.config("test", setup)
    env = task.env_fields("test", setup)
    size = Setup.parse(setup)
    out: dict[str, Any] = {
        "task": task_name,
        "setup": setup,
        "episodes": episodes,
        "seed": seed,
        "policies": {},
    }
    t0 = time.perf_counter()
    for name in policies:
        if name in CEILINGS:
            records = evaluate_ceiling(
                size,
                episodes,
                seed=seed,
                discrete=name == "ceiling_discrete",
                **env,
            )
        elif applicable(name, cfg.action_set, cfg.observation):
            policy = make_heuristic(
                name,
                cfg.n_sectors,
                derive_seed("suite", task_name, setup, name),
                action_set=cfg.action_set,
                observation=cfg.observation,
            )
            records = evaluate(
                policy,
                size,
                episodes,
                seed=seed,
                **{**env, "sensing": cfg.sensing, "observation": cfg.observation},
            )
        else:
            continue
        out["policies"][name] = _summary(records)
    out["seconds"] = time.perf_counter() - t0
    out["env_version"] = env_version()
    return out


def floors_preset(
    tasks: Sequence[str],
    setups: Sequence[str] | None,
    episodes: int,
    seed: int = FIRST_SEED,
) -> SuitePreset:
    """The preset that measures floors and ceilings on the engine (no learners).

    One repetition of every heuristic of the floor family applicable to a
    task and both ceilings, on each (task, setup) cell of ``tasks``
    (``["all"]``: every task; ``setups``: each task's own when ``None``), on
    the same ``episodes`` seeded episodes per cell (derived from ``seed``). Its
    name carries the episodes and the seed, so measurements of another size
    never mix in one database; rerunning resumes.
    """
    return SuitePreset(
        name=f"floors-e{episodes}-s{seed}",
        cells=tuple(plan_cells(tasks, setups)),
        repetitions=1,
        episodes=episodes,
        heuristics=HEURISTICS,
        ceilings=CEILINGS,
        learners=(),
        seed=seed,
    )


def floor_cells(db: str | Path, preset: str) -> list[dict[str, Any]]:
    """A floors preset's rows as cells (a ``floors.json``'s ``cells``).

    The scoring split (``test``) only; each cell holds every policy's success
    rate and outcome counts, as :func:`measure_cell` returns them.
    """
    rows, _ = report_rows(db, SUITE_RUNS, preset)
    cells: dict[tuple[str, str], dict[str, Any]] = {}
    for r in rows:
        if r["split"] != "test":
            continue
        cell = cells.setdefault(
            (r["task"], r["setup"]),
            {
                "task": r["task"],
                "setup": r["setup"],
                "episodes": r["episodes"],
                "seed": r["eval_seed"],
                "policies": {},
                "seconds": 0.0,
                "env_version": r["env_version"],
            },
        )
        codes = parse_outcomes(r["outcomes"])
        cell["policies"][r["policy"]] = {
            "success": r["success"] / r["episodes"],
            "outcomes": outcome_counts(codes),
            "mean_steps": r["mean_steps"],
            "codes": codes,
        }
        cell["seconds"] += r["eval_seconds"] or 0.0
    return list(cells.values())


def score(cell: dict[str, Any]) -> dict[str, Any]:
    """A cell's floor (best heuristic), ceilings and every heuristic's success."""
    pol = cell["policies"]
    heur = {k: v["success"] for k, v in pol.items() if k not in CEILINGS}
    floor = max(heur.values()) if heur else float("nan")
    best = [k for k, v in heur.items() if v == floor]
    return {
        "floor": floor,
        # Every heuristic that reaches the floor ("all" when they tie).
        "floor_policy": "all" if len(best) == len(heur) > 1 else "+".join(best),
        "ceiling": pol.get("ceiling", {}).get("success", float("nan")),
        "ceiling_discrete": pol.get("ceiling_discrete", {}).get(
            "success", float("nan")
        ),
        "episodes": cell["episodes"],
        "heuristics": heur,
    }


def load_results(path: Path) -> dict[str, Any]:
    """A ``floors.json`` (``{"cells": [...]}``), or an empty one."""
    if not path.is_file():
        return {"cells": []}
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def write_results(path: Path, data: dict[str, Any]) -> None:
    """Write a ``floors.json`` atomically."""
    text = json.dumps(data, indent=1) + "\n"

    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    atomic_write(path, write)


def plan_cells(
    tasks: Sequence[str], setups: Sequence[str] | None
) -> list[tuple[str, str]]:
    """The (task, setup) cells of ``tasks`` (``["all"]``: every task)."""
    names = list(TASKS) if list(tasks) == ["all"] else list(tasks)
    return [(t, s) for t in names for s in (setups or get_task(t).setups)]


def format_table(cells: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per cell, every policy's success, floor and ceiling."""
    order = {name: i for i, name in enumerate(TASKS)}

    def key(cell: dict[str, Any]) -> tuple[int, int, int]:
        robots, groups = parse_setup(cell["setup"])
        return (order.get(cell["task"], len(order)), groups, robots)

    rows = sorted(cells, key=key)
    cols = [*HEURISTICS, *CEILINGS]
    head = ["task", "setup", *cols, "floor", "gap"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for cell in rows:
        s = score(cell)
        vals = [
            f"{cell['policies'][c]['success']:.2f}" if c in cell["policies"] else "—"
            for c in cols
        ]
        gap = s["ceiling"] - s["floor"]
        lines.append(
            "| "
            + " | ".join(
                [
                    cell["task"],
                    Setup.parse(cell["setup"]).label,
                    *vals,
                    f"{s['floor']:.2f} ({s['floor_policy']})",
                    f"{gap:+.2f}",
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def format_outcomes(cells: Sequence[dict[str, Any]]) -> str:
    """Markdown: how the floor heuristic's and the ceiling's episodes ended."""
    order = {name: i for i, name in enumerate(TASKS)}
    labels: tuple[str, ...] = ("success", "collision", "lost", "captured", "timeout")
    # The obstacle column only where a map made such episodes (older files
    # have no count of them: 0).
    if any(
        p["outcomes"].get("obstacle", 0) for c in cells for p in c["policies"].values()
    ):
        labels = (*labels, "obstacle")
    head = ["task", "setup", "policy", *labels]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for cell in sorted(
        cells,
        key=lambda c: (
            order.get(c["task"], len(order)),
            *parse_setup(c["setup"])[::-1],
        ),
    ):
        s = score(cell)
        heur = {k: v for k, v in s["heuristics"].items() if v == s["floor"]}
        names = [*list(heur)[:1], *CEILINGS]
        for name in names:
            counts = cell["policies"][name]["outcomes"]
            lines.append(
                "| "
                + " | ".join(
                    [
                        cell["task"],
                        Setup.parse(cell["setup"]).label,
                        name,
                        *(str(counts.get(k, 0)) for k in labels),
                    ]
                )
                + " |"
            )
    return "\n".join(lines)


def stored_scores(data: dict[str, Any], note: str) -> dict[str, Any]:
    """The package's ``task_scores.json`` content from a ``floors.json``."""
    import segswarm

    cells = data["cells"]
    tasks: dict[str, dict[str, Any]] = {}
    for cell in cells:
        tasks.setdefault(cell["task"], {})[cell["setup"]] = score(cell)
    episodes = sorted({c["episodes"] for c in cells})
    seeds = sorted({c["seed"] for c in cells})
    versions = sorted({c["env_version"] for c in cells})
    return {
        "meta": {
            "episodes": episodes[0] if len(episodes) == 1 else episodes,
            "seed": seeds[0] if len(seeds) == 1 else seeds,
            "version": segswarm.__version__,
            "env_version": versions,
            "note": note,
        },
        "tasks": tasks,
    }


def normalise(task: str, setup: str, success: float) -> float:
    """A learner's normalised score on ``task`` at ``setup`` (stored scores)."""
    s = get_task(task).scores.get(setup)
    if s is None:
        raise ValueError(f"no stored floor/ceiling for {task} at {setup}")
    return normalised_score(success, s.floor, s.ceiling)
