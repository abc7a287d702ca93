r"""Run a policy for K episodes on a setup and record how every episode ended.

A policy is any callable ``obs -> action`` for the learner's seat: a trained
learner (:func:`baselines.nets.load_policy`), or a heuristic
(:mod:`baselines.heuristics`). Episodes are seeded ``seed, seed + 1, ...`` so two
policies evaluated with the same seed face the same initial scenes (common
random numbers: their difference has less variance than independent runs').

Example::

    python -m baselines.evaluate --policy follow --setup 5x2 --episodes 20
    python -m baselines.evaluate --policy segswarm/checkpoints/ddqn-5x1.pt \\
        --setup 10x1 --sensing global
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from baselines.common import Setup, make_gym_env
from baselines.heuristics import HEURISTICS, make_heuristic
from baselines.outcomes import OUTCOME_COLUMNS, outcome_counts
from segswarm.sim.outcomes import Outcome


@dataclass(frozen=True)
class EpisodeRecord:
    """How one evaluation episode went.

    Attributes:
        seed: The episode's reset seed.
        outcome: The :class:`~segswarm.sim.outcomes.Outcome` code it ended with.
        steps: Control steps until the learner finished.
        ret: Undiscounted return.
        segregated: Fraction of steps the swarm was segregated (all pairs).
    """

    seed: int
    outcome: int
    steps: int
    ret: float
    segregated: float

    @property
    def outcome_name(self) -> str:
        """The outcome's name (``"success"``, ``"lost"``...)."""
        return Outcome(self.outcome).label


def evaluate(
    policy: Callable[[np.ndarray], int],
    setup: Setup,
    episodes: int,
    *,
    seed: int = 0,
    sensing: str = "local",
    observation: str = "paper",
    **fields: Any,
) -> list[EpisodeRecord]:
    """Run ``policy`` for ``episodes`` episodes of ``setup``.

    Args:
        policy: ``obs -> action`` for the learner.
        setup: Robots per group x groups.
        episodes: K.
        seed: Episode i is reset with seed ``seed + i``.
        sensing: ``"local"`` or ``"global"``.
        observation: What the policy reads: any env observation (``"paper"``,
            ``"paper+goal"``, either with ``"+obstacles"``).
        **fields: More env config fields.

    Returns:
        One record per episode.
    """
    env = make_gym_env(setup, sensing=sensing, observation=observation, **fields)
    records = []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            ret, steps, seg = 0.0, 0, 0
            done = False
            while not done:
                obs, rew, term, trunc, info = env.step(policy(obs))
                ret += float(rew)
                steps += 1
                seg += int(info["swarm_segregated"])
                done = bool(term or trunc)
            records.append(
                EpisodeRecord(
                    seed=seed + i,
                    outcome=int(info["outcome"]),
                    steps=steps,
                    ret=ret,
                    segregated=seg / max(steps, 1),
                )
            )
    finally:
        env.close()
    return records


def summarise(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Counts per outcome and means of steps, return and segregated fraction."""
    n = len(records)
    out: dict[str, Any] = {"episodes": n}
    out.update(outcome_counts([r.outcome for r in records]))
    out["success_rate"] = out["success"] / n if n else float("nan")
    for key, attr in (("steps", "steps"), ("ret", "ret"), ("segregated", "segregated")):
        vals = [getattr(r, attr) for r in records]
        out[f"mean_{key}"] = float(np.mean(vals)) if vals else float("nan")
    return out


#: The result columns of a summary (:func:`summary_cells`), in table order.
SUMMARY_COLUMNS = (
    "episodes",
    *OUTCOME_COLUMNS,
    "mean_steps",
    "mean_return",
    "mean_segregated",
)


def summary_cells(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A results row's :data:`SUMMARY_COLUMNS` from :func:`summarise`'s summary."""
    return {
        "episodes": summary["episodes"],
        **{k: summary[k] for k in OUTCOME_COLUMNS},
        "mean_steps": summary["mean_steps"],
        "mean_return": summary["mean_ret"],
        "mean_segregated": summary["mean_segregated"],
    }


def make_policy(
    name: str, n_sectors: int = 8, seed: int = 0, observation: str = "paper"
) -> Any:
    """A heuristic by name (reading ``observation``), or a trained learner.

    A learner comes from a ``.pt`` or ``.npz`` path and reads what it was
    trained on.
    """
    if name in HEURISTICS:
        return make_heuristic(name, n_sectors, seed, observation=observation)
    from baselines.inference import load_policy

    return load_policy(name)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: evaluate a policy, print a JSON summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--policy",
        default="follow",
        help=f"one of {HEURISTICS} or a .pt/.npz checkpoint (default: follow)",
    )
    parser.add_argument(
        "--setup", default="5r×2g", help="ROBOTSr×GROUPSg (default 5r×2g)"
    )
    parser.add_argument("--episodes", type=int, default=20, help="K (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--sensing", default="local", choices=("local", "global"))
    parser.add_argument(
        "--observation",
        default=None,
        help="an env observation, e.g. paper, paper+goal, paper+goal+obstacles "
        "(default: the checkpoint's, else paper)",
    )
    parser.add_argument("--episodes-out", help="write per-episode records (JSON)")
    args = parser.parse_args(argv)
    policy = make_policy(
        args.policy, seed=args.seed, observation=args.observation or "paper"
    )
    observation = args.observation or getattr(policy, "observation", "paper")
    t0 = time.perf_counter()
    records = evaluate(
        policy,
        Setup.from_input(args.setup),
        args.episodes,
        seed=args.seed,
        sensing=args.sensing,
        observation=observation,
    )
    summary = summarise(records)
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    json.dump(summary, sys.stdout, indent=1)
    print()
    if args.episodes_out:
        with open(args.episodes_out, "w") as fh:
            json.dump([asdict(r) for r in records], fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
