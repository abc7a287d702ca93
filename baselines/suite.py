r"""Floors and ceilings of the task suite (:mod:`segswarm.tasks`), per task and setup.

For every (task, setup) *cell* the same seeded episodes (seed, seed + 1, ...)
are given to

* each heuristic of the floor family (:data:`baselines.heuristics.HEURISTICS`,
  those applicable to the task's action set and observation): the **floor** is
  the best of them;
* the scripted policy driving the learner's seat (:mod:`baselines.ceiling`):
  the **ceiling**, commanded directly, and ``ceiling_discrete``, snapped to the
  task's actions.

Scores are measured on the task's scoring split (``split="test"``). A
learner's normalised score is (success - floor) / (ceiling - floor)
(:func:`segswarm.tasks.normalised_score`).

Commands::

    python -m baselines.suite floors --task all --episodes 30 --out results/suite
    python -m baselines.suite table --results results/suite/floors.json
    python -m baselines.suite store --results results/suite/floors.json
    python -m baselines.suite report --db results/suite/segswarm.sqlite --out DIR
    python -m baselines.suite standard --db DB --out DIR   # every standard preset
    python -m baselines.suite ablation --db DB --base suite --variant NAME
    python -m baselines.suite retest --db DB --preset suite --mode greedy
    python -m baselines.suite curves --db DB --preset suite-rest --out DIR

``floors`` writes ``DIR/floors.json`` after every cell and skips cells already
there (so it resumes); ``store`` writes the floors and ceilings into the
package's ``segswarm/task_scores.json``, which :data:`segswarm.tasks.TASKS`
reads.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from baselines.ceiling import evaluate_ceiling
from baselines.common import Setup, atomic_write, derive_seed
from baselines.evaluate import EpisodeRecord, evaluate
from baselines.heuristics import HEURISTICS, applicable, make_heuristic
from baselines.outcomes import outcome_counts
from baselines.results import env_version
from segswarm.tasks import (
    SCORES_FILE,
    TASKS,
    Task,
    get_task,
    normalised_score,
    parse_setup,
)

CEILINGS = ("ceiling", "ceiling_discrete")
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


def _write(path: Path, data: dict[str, Any]) -> None:
    text = json.dumps(data, indent=1) + "\n"

    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    atomic_write(path, write)


def _cells(tasks: Sequence[str], setups: Sequence[str] | None) -> list[tuple[str, str]]:
    names = list(TASKS) if list(tasks) == ["all"] else list(tasks)
    return [(t, s) for t in names for s in (setups or get_task(t).setups)]


def cmd_floors(args: argparse.Namespace) -> int:
    """Measure every missing cell, writing ``DIR/floors.json`` after each."""
    path = Path(args.out) / "floors.json"
    data = load_results(path)
    done = {(c["task"], c["setup"]) for c in data["cells"]}
    setups = (
        [Setup.from_input(s).name for s in args.setups.split(",")]
        if args.setups
        else None
    )
    todo = [c for c in _cells(args.task.split(","), setups) if c not in done]
    jobs = [(t, s, args.episodes, args.seed) for t, s in todo]
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            for cell in pool.map(_measure, jobs):
                _add(path, data, cell)
    else:
        for job in jobs:
            _add(path, data, _measure(job))
    print(format_table(data["cells"]))
    return 0


def _measure(job: tuple[str, str, int, int]) -> dict[str, Any]:
    return measure_cell(*job)


def _add(path: Path, data: dict[str, Any], cell: dict[str, Any]) -> None:
    data["cells"].append(cell)
    _write(path, data)
    s = score(cell)
    print(
        f"{cell['task']:>11} {cell['setup']:>5}: floor {s['floor']:.2f} "
        f"({s['floor_policy']}), ceiling {s['ceiling']:.2f} / "
        f"{s['ceiling_discrete']:.2f}, {cell['seconds']:.0f} s",
        flush=True,
    )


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


def cmd_store(args: argparse.Namespace) -> int:
    """Write the floors and ceilings of a ``floors.json`` into the package."""
    import segswarm

    data = load_results(Path(args.results))
    target = Path(args.to or Path(segswarm.__file__).parent / SCORES_FILE)
    _write(target, stored_scores(data, args.note))
    print(f"wrote {target}: {len(data['cells'])} cells")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    """Print the Markdown table of a ``floors.json`` (and how episodes ended)."""
    cells = load_results(Path(args.results))["cells"]
    print(format_table(cells))
    if args.outcomes:
        print()
        print(format_outcomes(cells))
    return 0


def normalise(task: str, setup: str, success: float) -> float:
    """A learner's normalised score on ``task`` at ``setup`` (stored scores)."""
    s = get_task(task).scores.get(setup)
    if s is None:
        raise ValueError(f"no stored floor/ceiling for {task} at {setup}")
    return normalised_score(success, s.floor, s.ceiling)


def cmd_report(args: argparse.Namespace) -> int:
    """Write the suite study's results pages (:mod:`baselines.suite_report`)."""
    from baselines.suite_report import report

    print(report(args.db, args.out, args.preset))
    return 0


def cmd_standard(args: argparse.Namespace) -> int:
    """The standard presets' pages and overview (:mod:`baselines.suite_overview`)."""
    from baselines.suite_overview import report_standard

    print(report_standard(args.db, args.out))
    return 0


def cmd_ablation(args: argparse.Namespace) -> int:
    """An ablation preset against its base (:mod:`baselines.suite_ablation`)."""
    from baselines.suite_ablation import report_ablation

    print(report_ablation(args.db, args.base, args.variant, args.out))
    return 0


def cmd_retest(args: argparse.Namespace) -> int:
    """Re-test a preset's kept learners (:mod:`baselines.suite_retest`)."""
    import torch

    from baselines.suite_retest import retest, retested_preset

    torch.set_num_threads(1)  # a small network, one observation per call
    tasks = [t for t in args.task.split(",") if t]
    n = retest(args.db, args.preset, args.mode, tasks)
    print(f"{n} rows of {retested_preset(args.preset, args.mode)} written")
    return 0


def cmd_curves(args: argparse.Namespace) -> int:
    """A preset's learners' training curves (:mod:`baselines.suite_curves`)."""
    from baselines.suite_curves import backfill, report_curves
    from baselines.suite_presets import LEARNERS

    if (args.task or args.policy) and not args.backfill:
        print(
            "note: --task and --policy choose what --backfill trains; the page "
            "covers every learner of the preset"
        )
    if args.backfill:
        tasks = [t for t in args.task.split(",") if t]
        policies = [p for p in args.policy.split(",") if p]
        done = backfill(args.db, args.preset, tasks, policies or LEARNERS)
        matched = sum(done.values())
        print(f"{len(done)} learners trained again, {matched} with equal weights")
    print(report_curves(args.db, args.preset, args.out))
    return 0


#: ``baselines.suite_retest.MODES``, spelled out: that module imports torch,
#: the parser must not (a test checks that they agree).
RETEST_MODES = ("epsilon", "greedy", "sample")


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m baselines.suite`` argument parser."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("floors", help="measure floors and ceilings")
    f.add_argument("--task", default="all", help="task names, commas, or all")
    f.add_argument("--setups", default="", help="setups, commas (default: the task's)")
    f.add_argument("--episodes", type=int, default=30, help="episodes per cell")
    f.add_argument("--seed", type=int, default=FIRST_SEED, help="first episode seed")
    f.add_argument("--out", required=True, help="output folder (floors.json)")
    f.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    f.set_defaults(func=cmd_floors)
    t = sub.add_parser("table", help="print the table of a floors.json")
    t.add_argument("--results", required=True, help="a floors.json")
    t.add_argument(
        "--outcomes", action="store_true", help="also how the episodes ended"
    )
    t.set_defaults(func=cmd_table)
    s = sub.add_parser("store", help="store floors and ceilings in the package")
    s.add_argument("--results", required=True, help="a floors.json")
    s.add_argument("--to", default=None, help="target (default: the package's)")
    s.add_argument("--note", default="", help="provenance note stored with them")
    s.set_defaults(func=cmd_store)
    r = sub.add_parser("report", help="results pages of a suite study's database")
    r.add_argument("--db", required=True, help="SQLite results database")
    r.add_argument("--out", required=True, help="folder for the pages")
    r.add_argument("--preset", default=None, help="only this preset's rows")
    r.set_defaults(func=cmd_report)
    a = sub.add_parser(
        "standard", help="the standard presets' pages and the suite's overview"
    )
    a.add_argument("--db", required=True, help="SQLite results database")
    a.add_argument("--out", required=True, help="folder of the overview and pages")
    a.set_defaults(func=cmd_standard)
    b = sub.add_parser("ablation", help="an ablation preset against its base preset")
    b.add_argument("--db", required=True, help="SQLite results database")
    b.add_argument("--base", required=True, help="the base preset, e.g. suite")
    b.add_argument("--variant", required=True, help="the ablation preset")
    b.add_argument("--out", default=None, help="write the page here (Markdown)")
    b.set_defaults(func=cmd_ablation)
    rt = sub.add_parser(
        "retest", help="re-test a preset's kept learners, acting another way"
    )
    rt.add_argument("--db", required=True, help="SQLite results database")
    rt.add_argument("--preset", required=True, help="the preset whose learners")
    rt.add_argument(
        "--mode",
        required=True,
        choices=RETEST_MODES,
        help="greedy, sample: PPO's learners; epsilon: Double DQN's, epsilon-greedy "
        "at its final exploration rate",
    )
    rt.add_argument("--task", default="", help="only these tasks, commas")
    rt.set_defaults(func=cmd_retest)
    c = sub.add_parser("curves", help="a preset's kept learners' training curves")
    c.add_argument("--db", required=True, help="SQLite results database")
    c.add_argument("--preset", required=True, help="the preset whose learners")
    c.add_argument("--out", required=True, help="folder for the page and figures")
    c.add_argument(
        "--backfill",
        action="store_true",
        help="first train learners kept without a curve again (their recorded "
        "config) and store the curve where the weights match",
    )
    c.add_argument("--task", default="", help="backfill only these tasks, commas")
    c.add_argument("--policy", default="", help="backfill only these learners, commas")
    c.set_defaults(func=cmd_curves)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module doc)."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
