r"""The searched floor: a black-box search over the rule family of ``rules``.

A task's published floor is the best of a few hand-written heuristics. This
module asks how far a *searched* memoryless rule gets instead: CMA-ES (the
``cma`` package) over the weights of :class:`baselines.scoring.rules.RulePolicy`,
each candidate scored on training episodes only, the winner frozen and then
scored on held-out episodes it never saw.

**Seeds.** Every episode is a reset seed. The project's test episodes use
seeds below 10⁹ + a few hundred (the floors 1000-1199, the studies'
``derive_seed(...) % 10**9`` plus the episode index), so the search draws
from ranges above them: search seed s trains on
``TRAIN_SEEDS + s * 10**6 + ...`` (generation g on its own block of
``episodes`` seeds, shared by the whole population of that generation: common
random numbers, so candidates are ranked on the same scenes), and picks its
winner among the finalists on ``selection`` seeds from the same block's
:data:`SELECTION_OFFSET`; held-out scoring uses ``HELD_OUT_SEEDS + i``, apart
from all of them.

**Objective** (maximised): the success rate plus :data:`PROGRESS_WEIGHT` times
the mean progress (the fraction of its initial distance to the goal the learner
had covered when its episode ended, clipped to [0, 1]). The progress term
mostly breaks ties between rules that succeed equally often (all of it is
worth one success in 50 episodes), which gives the search a slope to climb
where no candidate succeeds yet.

**Budget** ``GxPxE``: G generations of P candidates, each on E episodes per
task, plus the finalists' re-scoring (the best candidate of each of the top
``finalists`` generations and the final CMA mean, on ``selection`` episodes
each): G·P·E + (finalists + 1)·selection episodes per task.

Every episode runs through segswarm's public API: batched worlds
(:class:`segswarm.vector.SegregationVectorEnv`), each world reset with an
explicit seed and, when its episode ends, reset again with the next seed of the
queue, so each episode is the one a lone env reset with that seed gives (tested
against lone-env rollouts). The search is deterministic given its seed.

Example::

    python -m baselines.scoring.search --task unassisted --setup 10x3 \
        --budget 12x10x24 --out results/floors/unassisted-10x3.json
    python -m baselines.scoring.search --task paper,unassisted,no-goal,doorway,pillars \
        --setup 10x3 --budget 12x10x6 --out results/floors/all-10x3.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import segswarm
from baselines.scoring.batched import OUTCOME_NAMES as OUTCOME_NAMES
from baselines.scoring.batched import PROGRESS_WEIGHT as PROGRESS_WEIGHT
from baselines.scoring.batched import WORLDS as WORLDS
from baselines.scoring.batched import BatchPolicy as BatchPolicy
from baselines.scoring.batched import EpisodeResult as EpisodeResult
from baselines.scoring.batched import RowPolicy as RowPolicy
from baselines.scoring.batched import evaluate as evaluate
from baselines.scoring.batched import objective as objective
from baselines.scoring.batched import summarise as summarise
from baselines.scoring.rules import DEFAULTS, PARAM_NAMES, RulePolicy, as_mapping
from segswarm.config import SegregationConfig

#: First training seed (search seed s uses the block of 10**6 from
#: ``TRAIN_SEEDS + s * 10**6``): above every test seed the project uses.
TRAIN_SEEDS = 1_100_000_000
#: First held-out seed; held-out episode i is ``HELD_OUT_SEEDS + i``.
HELD_OUT_SEEDS = 1_200_000_000
#: Seeds of one search seed's training block.
BLOCK = 1_000_000
#: Where in a block the finalists' selection episodes start.
SELECTION_OFFSET = 900_000


@dataclass(frozen=True)
class Budget:
    """A search budget.

    Attributes:
        generations: CMA-ES generations G.
        population: Candidates per generation P.
        episodes: Training episodes per candidate and task E.
        finalists: Generations whose best candidate is re-scored at the end
            (the top ones by their generation score), besides the final mean.
        selection: Training episodes per finalist and task for that re-scoring.
    """

    generations: int
    population: int
    episodes: int
    finalists: int = 3
    selection: int = 50

    @classmethod
    def parse(cls, text: str, finalists: int = 3, selection: int = 50) -> Budget:
        """``"GxPxE"`` (e.g. ``"12x10x24"``) with the finalists' re-scoring."""
        parts = text.lower().replace("×", "x").split("x")
        if len(parts) != 3 or not all(p.strip().isdigit() for p in parts):
            raise ValueError(f"budget must be GxPxE, e.g. 12x10x24: got {text!r}")
        g, p, e = (int(x) for x in parts)
        budget = cls(g, p, e, finalists, selection)
        if min(g, p, e, selection) < 1 or finalists < 0:
            raise ValueError(f"every part of the budget must be >= 1: {budget}")
        if p < 2:
            raise ValueError("CMA-ES needs a population of at least 2")
        return budget

    @property
    def episodes_per_task(self) -> int:
        """Every episode the search runs on one task."""
        search = self.generations * self.population * self.episodes
        return search + (self.finalists + 1) * self.selection


def train_seeds(search_seed: int, generation: int, episodes: int) -> list[int]:
    """Generation ``generation``'s training seeds (shared by its population)."""
    first = TRAIN_SEEDS + search_seed * BLOCK + generation * episodes
    if generation * episodes + episodes > SELECTION_OFFSET:
        raise ValueError("the budget's training episodes overflow their seed block")
    return list(range(first, first + episodes))


def selection_seeds(search_seed: int, episodes: int) -> list[int]:
    """The finalists' re-scoring seeds (training range, apart from every generation)."""
    first = TRAIN_SEEDS + search_seed * BLOCK + SELECTION_OFFSET
    return list(range(first, first + episodes))


def held_out_seeds(episodes: int, first: int = HELD_OUT_SEEDS) -> list[int]:
    """The held-out seeds: ``first, first + 1, ...``."""
    return list(range(first, first + episodes))


def task_configs(tasks: Sequence[str], setup: str) -> dict[str, SegregationConfig]:
    """Each task's training-split config at ``setup`` (one learner)."""
    return {name: segswarm.get_task(name).config("train", setup) for name in tasks}


def score(
    params: Sequence[float] | np.ndarray,
    configs: dict[str, SegregationConfig],
    seeds: Sequence[int],
    *,
    worlds: int = WORLDS,
) -> dict[str, list[EpisodeResult]]:
    """Every task's results for the rule ``params`` on ``seeds``."""
    return {
        name: evaluate(RulePolicy.for_config(params, cfg), cfg, seeds, worlds=worlds)
        for name, cfg in configs.items()
    }


def mean_objective(results: dict[str, list[EpisodeResult]]) -> float:
    """The objective averaged over tasks (each task weighs the same)."""
    return float(np.mean([objective(r) for r in results.values()]))


def search(
    tasks: Sequence[str],
    setup: str,
    budget: Budget,
    *,
    seed: int = 0,
    sigma: float = 1.0,
    x0: Sequence[float] | np.ndarray | None = None,
    worlds: int = WORLDS,
    log: Callable[[str], None] | None = None,
    configs: dict[str, SegregationConfig] | None = None,
    seeds_of: Callable[[int, int], list[int]] | None = None,
    max_frames: int | None = None,
) -> dict[str, Any]:
    """CMA-ES over the rule family on training seeds; the chosen parameters.

    Args:
        tasks: Task names; with several, a candidate's score is the mean over
            them (one parameter set for all).
        setup: Setup key, e.g. ``"10x3"``.
        budget: Generations, population, episodes (:class:`Budget`).
        seed: Search seed: CMA-ES's sampler and the training seed block.
        sigma: CMA-ES's initial step size (the weights are of order 1).
        x0: Start (default :data:`baselines.scoring.rules.DEFAULTS`).
        worlds: Batched worlds per evaluation.
        log: Called with a line per generation, if given.
        configs: The env configs to search in, by name (default: each task's
            training split at ``setup``, :func:`task_configs`).
        seeds_of: ``(generation, episodes) -> seeds`` of a generation (its
            selection episodes are asked for as generation ``-1``); default
            the seed blocks of ``seed`` (:func:`train_seeds`).
        max_frames: Stop after the generation whose episodes bring the
            learner-seat steps to this many (``budget.generations`` stays the
            cap); the finalists' re-scoring comes on top.

    Returns:
        A JSON-ready dict: ``params`` (name -> value), ``vector``, ``train``
        (the chosen rule's summary per task on the selection seeds),
        ``history`` (per generation: best, median, the seeds used), the
        ``finalists`` and ``seconds``.
    """
    import cma  # only the search needs it

    if seeds_of is None and not 0 <= seed < (HELD_OUT_SEEDS - TRAIN_SEEDS) // BLOCK:
        raise ValueError(f"seed must be in [0, 100): got {seed}")
    if configs is None:
        configs = task_configs(tasks, setup)

    def generation_seeds(g: int, episodes: int) -> list[int]:
        if seeds_of is not None:
            return seeds_of(g, episodes)
        if g < 0:
            return selection_seeds(seed, episodes)
        return train_seeds(seed, g, episodes)

    start = np.asarray(DEFAULTS if x0 is None else x0, dtype=np.float64)
    es = cma.CMAEvolutionStrategy(
        start.tolist(),
        sigma,
        # cma reads seed 0 as "from the clock": shift it to stay reproducible.
        {"popsize": budget.population, "seed": seed + 1, "verbose": -9},
    )
    t0 = time.perf_counter()
    history: list[dict[str, Any]] = []
    gen_best: list[tuple[float, int, np.ndarray]] = []
    frames = 0
    for g in range(budget.generations):
        if max_frames is not None and frames >= max_frames:
            break
        seeds = generation_seeds(g, budget.episodes)
        xs = [np.asarray(x, dtype=np.float64) for x in es.ask()]
        results = [score(x, configs, seeds, worlds=worlds) for x in xs]
        frames += sum(e.steps for res in results for r in res.values() for e in r)
        fits = [mean_objective(res) for res in results]
        es.tell([x.tolist() for x in xs], [-f for f in fits])  # cma minimises
        best = int(np.argmax(fits))
        gen_best.append((fits[best], g, xs[best]))
        history.append(
            {
                "generation": g,
                "seeds": [seeds[0], seeds[-1]],
                "best": fits[best],
                "median": float(np.median(fits)),
                "sigma": float(es.sigma),
                "frames": frames,
                "seconds": time.perf_counter() - t0,
            }
        )
        if log is not None:
            log(
                f"gen {g:2d}: best {fits[best]:.3f} median {np.median(fits):.3f} "
                f"sigma {es.sigma:.2f} ({time.perf_counter() - t0:.0f} s)"
            )
    # Ties by generation score go to the later generation (the search moved on).
    top = sorted(gen_best, key=lambda t: (t[0], t[1]), reverse=True)
    candidates = [(f"gen {g}", x) for _, g, x in top[: budget.finalists]]
    candidates.append(("mean", np.asarray(es.mean, dtype=np.float64)))
    sel = generation_seeds(-1, budget.selection)
    finalists = []
    for label, x in candidates:
        res = score(x, configs, sel, worlds=worlds)
        frames += sum(e.steps for r in res.values() for e in r)
        finalists.append(
            {
                "label": label,
                "objective": mean_objective(res),
                "vector": x.tolist(),
                "train": {n: summarise(r) for n, r in res.items()},
            }
        )
    # The first of equal finalists wins (the best generation's before the mean).
    chosen = max(finalists, key=lambda f: f["objective"])
    seconds = time.perf_counter() - t0
    if log is not None:
        log(f"chose {chosen['label']}: objective {chosen['objective']:.3f}")
    return {
        "tasks": list(tasks),
        "setup": setup,
        "algorithm": "CMA-ES (cma package)",
        "cma_version": cma.__version__,
        "budget": {**asdict(budget), "episodes_per_task": budget.episodes_per_task},
        "search_seed": seed,
        "sigma0": sigma,
        "x0": start.tolist(),
        "objective": f"success rate + {PROGRESS_WEIGHT} x mean progress",
        "seeds": {
            "train": (
                [train_seeds(seed, 0, budget.episodes)[0], sel[0] - 1]
                if seeds_of is None
                else "drawn per generation by the caller (seeds_of)"
            ),
            "per_generation": budget.episodes,
            "selection": [sel[0], sel[-1]] if seeds_of is None else sel,
        },
        "params": as_mapping(chosen["vector"]),
        "vector": chosen["vector"],
        "chosen": chosen["label"],
        "train": chosen["train"],
        "finalists": finalists,
        "history": history,
        "frames": frames,
        "seconds": seconds,
    }


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` atomically (a temp file, then replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: search, score the winner on held-out seeds, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--task", required=True, help="a task name, or several joined by commas"
    )
    parser.add_argument("--setup", default="10x3", help="setup key (default 10x3)")
    parser.add_argument(
        "--budget", default="12x10x24", help="GENERATIONSxPOPULATIONxEPISODES"
    )
    parser.add_argument("--finalists", type=int, default=3)
    parser.add_argument(
        "--selection", type=int, default=50, help="episodes per finalist and task"
    )
    parser.add_argument("--held-out", type=int, default=100, help="held-out episodes")
    parser.add_argument("--seed", type=int, default=0, help="search seed, 0-99")
    parser.add_argument("--sigma", type=float, default=1.0)
    parser.add_argument("--worlds", type=int, default=WORLDS)
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    tasks = [t.strip() for t in args.task.split(",") if t.strip()]
    budget = Budget.parse(args.budget, args.finalists, args.selection)

    def log(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    out = search(
        tasks,
        args.setup,
        budget,
        seed=args.seed,
        sigma=args.sigma,
        worlds=args.worlds,
        log=log,
    )
    t0 = time.perf_counter()
    held = held_out_seeds(args.held_out)
    res = score(
        out["vector"], task_configs(tasks, args.setup), held, worlds=args.worlds
    )
    out["held_out"] = {n: summarise(r) for n, r in res.items()}
    out["seeds"]["held_out"] = [held[0], held[-1]]
    out["held_out_seconds"] = time.perf_counter() - t0
    out["param_names"] = list(PARAM_NAMES)
    write_json(args.out, out)
    for name, s in out["held_out"].items():
        log(f"{name}: held-out success {s['success_rate']:.2f} ({s['episodes']} eps)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
