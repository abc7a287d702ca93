"""The searched floor as a learner: CMA-ES over a memoryless rule family.

A floor is only a floor if simple rules cannot beat it. This learner is the
strongest simple rule the project knows how to find: CMA-ES (the ``cma``
package, :func:`baselines.scoring.search.search`) over the weights of
:class:`baselines.scoring.rules.RulePolicy` - a memoryless, observation-only
scoring of the actions (own and other counts per sector and ring, the goal
direction where observed, obstacle distances where observed) - with the
*interaction budget of a learner*: its search stops once the candidates'
episodes have used ``total_frames`` learner steps (the studies give it the
task's training frames, as they give Double DQN and PPO). At the end, the
finalists of the search and every hand-written heuristic of the floor family
applicable to the task are scored on the same selection episodes; the best of
them is kept. So the rows of ``rule-search`` are a floor chosen on training
episodes only, frozen, then tested on the study's test episodes like any
learner, one training repetition per row.

Seeds: every training episode's reset seed is drawn by a generator seeded with
the run's seed, in ``[TRAIN_SEEDS, HELD_OUT_SEEDS)`` (above 1.1 x 10⁹: apart
from every test episode the studies run, whose seeds are below 10⁹ plus the
episode count).

Registered as ``rule-search`` (:mod:`baselines.learners`); its checkpoint is a
plain dict (``segswarm-rules-v1``): the chosen rule's weights or heuristic, the
search's history, the frames used.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from baselines.common import (
    add_dataclass_args,
    dataclass_from_args,
    field_,
    resolve_observation,
    world_config,
    world_fields,
)
from baselines.scoring.batched import RowPolicy, evaluate, objective, summarise
from baselines.scoring.heuristics import HEURISTICS, applicable, make_heuristic
from baselines.scoring.rules import PARAM_NAMES, RulePolicy, start_vector
from baselines.scoring.search import HELD_OUT_SEEDS, TRAIN_SEEDS, Budget, search

if TYPE_CHECKING:
    from baselines.learners import Learner
    from segswarm.config import SegregationConfig

FORMAT = "segswarm-rules-v1"
START_CHOICES = ("prior", "defaults")


@dataclass(frozen=True)
class RuleSearchConfig:
    """One search: where, for how many learner steps, with which CMA-ES."""

    setup: str = field_("10x3", "ROBOTSxGROUPS of the training world")
    seed: int = field_(0, "seed of CMA-ES and of the training episodes")
    task: str = field_("", "the suite task trained in (its training split)")
    env: dict[str, Any] = field(
        default_factory=dict, metadata={"help": "more env config fields"}
    )
    observation: str = field_("", "observation ('': the task's)")
    total_frames: int = field_(300_000, "learner steps the search may use")
    population: int = field_(10, "CMA-ES candidates per generation")
    episodes: int = field_(24, "episodes per candidate and generation")
    max_generations: int = field_(200, "cap on generations")
    finalists: int = field_(3, "best generations re-scored at the end")
    selection: int = field_(50, "episodes of the final selection")
    start: str = field_(
        "prior", "prior (an earlier search's rule for the task) or defaults"
    )
    sigma: float = field_(1.0, "CMA-ES's initial step size")
    worlds: int = field_(8, "batched worlds per evaluation")
    out: str = field_("", "unused (no files): the study saves the checkpoint")
    progress: bool = field_(False, "a line per generation")
    tensorboard: bool = field_(False, "unused")

    def __post_init__(self) -> None:
        """Validate the budget early, naming the field."""
        for name in ("total_frames", "episodes", "max_generations", "selection"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1: got {getattr(self, name)}")
        if self.population < 2:
            raise ValueError(f"population must be >= 2: got {self.population}")
        if self.start not in START_CHOICES:
            raise ValueError(f"start must be one of {START_CHOICES}: {self.start!r}")


def train_config(cfg: RuleSearchConfig) -> SegregationConfig:
    """The env config the search runs in: the task's training world."""
    observation = resolve_observation(cfg.task, cfg.env, cfg.observation)
    fields = world_fields(cfg.task, cfg.env, observation=observation)
    robots, _, groups = cfg.setup.partition("x")
    return world_config(
        {**fields, "robots_per_group": int(robots), "n_groups": int(groups)}
    )


def _seed_source(seed: int) -> Any:
    """``(generation, episodes) -> seeds`` drawn from the training range."""
    rng = np.random.default_rng(seed)

    def seeds_of(generation: int, episodes: int) -> list[int]:
        del generation  # drawn in call order: the search asks in order
        return [int(s) for s in rng.integers(TRAIN_SEEDS, HELD_OUT_SEEDS, episodes)]

    return seeds_of


def train(cfg: RuleSearchConfig) -> dict[str, Any]:
    """Search, then keep the best of the finalists and the heuristics."""
    t0 = time.perf_counter()
    env_cfg = train_config(cfg)
    seeds_of = _seed_source(cfg.seed)
    budget = Budget(cfg.max_generations, cfg.population, cfg.episodes)
    budget = dataclasses.replace(
        budget, finalists=cfg.finalists, selection=cfg.selection
    )
    found = search(
        [cfg.task or "world"],
        cfg.setup,
        budget,
        seed=cfg.seed,
        sigma=cfg.sigma,
        x0=start_vector(cfg.task, cfg.start),
        worlds=cfg.worlds,
        configs={cfg.task or "world": env_cfg},
        seeds_of=seeds_of,
        max_frames=cfg.total_frames,
        log=print if cfg.progress else None,
    )
    selection = found["seeds"]["selection"]
    frames = int(found["frames"])
    best = max(found["finalists"], key=lambda f: f["objective"])
    # Every candidate's score on the same selection episodes: the search's
    # pick, its start (a search never keeps less than it began with), and the
    # hand-written heuristics (random draws: no fixed rule to keep).
    choices = {"search": float(best["objective"])}
    summaries = {"search": next(iter(best["train"].values()))}
    x0 = start_vector(cfg.task, cfg.start)
    candidates: dict[str, Any] = {"start": RulePolicy.for_config(x0, env_cfg)}
    for name in HEURISTICS:
        if name != "random" and applicable(
            name, env_cfg.action_set, env_cfg.observation
        ):
            candidates[name] = RowPolicy(
                make_heuristic(
                    name,
                    env_cfg.n_sectors,
                    cfg.seed,
                    action_set=env_cfg.action_set,
                    observation=env_cfg.observation,
                )
            )
    for name, policy in candidates.items():
        res = evaluate(policy, env_cfg, selection, worlds=cfg.worlds)
        frames += sum(r.steps for r in res)
        choices[name], summaries[name] = objective(res), summarise(res)
    # Ties: the search's pick, then the start, then the heuristics in order.
    order = list(choices)
    choice = max(order, key=lambda k: (choices[k], -order.index(k)))
    params = {"search": best["vector"], "start": x0.tolist()}.get(choice, x0.tolist())
    seconds = time.perf_counter() - t0
    return {
        "format": FORMAT,
        "config": {
            **dataclasses.asdict(cfg),
            "sensing": env_cfg.sensing,
            "observation": env_cfg.observation,
        },
        "kept": "rule" if choice in ("search", "start") else choice,
        "choice": choice,
        "params": [float(x) for x in params],
        "param_names": list(PARAM_NAMES),
        "selection_objective": choices,
        "selection": summaries[choice],
        "history": found["history"],
        "n_sectors": env_cfg.n_sectors,
        "action_set": env_cfg.action_set,
        "n_actions": env_cfg.n_actions,
        "frames": frames,
        "train_seconds": seconds,
        "fps": frames / max(seconds, 1e-9),
        "explored_states": None,
    }


def trained_policy(learner: Learner, ckpt: dict[str, Any], seed: int) -> Any:
    """The kept rule (or heuristic), acting deterministically."""
    cfg = ckpt["config"]
    if ckpt["kept"] != "rule":
        return make_heuristic(
            ckpt["kept"],
            int(ckpt["n_sectors"]),
            seed,
            action_set=ckpt["action_set"],
            observation=cfg["observation"],
        )
    return RulePolicy(
        np.asarray(ckpt["params"], dtype=np.float64),
        int(ckpt["n_sectors"]),
        ckpt["action_set"],
        cfg["observation"],
    )


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> RuleSearchConfig:
    """One search on setup ``where`` with ``overrides`` over the defaults."""
    return RuleSearchConfig(**{**overrides, "setup": where, "seed": seed})


CONFIG = RuleSearchConfig


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: one search, printed."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    add_dataclass_args(parser, RuleSearchConfig)
    cfg = dataclass_from_args(RuleSearchConfig, parser.parse_args(argv))
    ckpt = train(dataclasses.replace(cfg, progress=True))
    print(
        f"kept {ckpt['kept']} after {ckpt['frames']} frames "
        f"({ckpt['train_seconds']:.0f} s): {ckpt['selection_objective']}"
    )
    return 0
