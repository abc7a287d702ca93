"""Batched evaluation: a policy for many seeded episodes through batched worlds.

Every episode runs through segswarm's public API: batched worlds
(:class:`segswarm.vector.SegregationVectorEnv`), each world reset with an
explicit seed and, when its episode ends, reset again with the next seed of the
queue, so each episode is the one a lone env reset with that seed gives (tested
against lone-env rollouts); the policy acts once per step for all worlds
(:class:`BatchPolicy`). The searched floor (:mod:`baselines.scoring.search`)
scores its candidates with it. Its :func:`objective` is the success rate plus
:data:`PROGRESS_WEIGHT` times the mean progress (the fraction of its initial
distance to the goal the learner had covered when its episode ended, clipped
to [0, 1]), which only breaks ties between rules that succeed equally often.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from segswarm import Outcome
from segswarm.config import SegregationConfig
from segswarm.vector import SegregationVectorEnv

#: Weight of the mean progress in the objective (module doc).
PROGRESS_WEIGHT = 0.02


#: Batched worlds per evaluation: enough to batch the scripted policy, few
#: enough that the last episodes of a queue do not leave many worlds idle.
WORLDS = 8


OUTCOME_NAMES = tuple(o.label for o in Outcome)


class BatchPolicy(Protocol):
    """What :func:`evaluate` runs: (n, d) observations -> (n,) actions.

    A policy may also define ``begin(world, reset_seed)``, called whenever
    world ``world`` starts the episode reset with ``reset_seed`` (where a
    policy restarts the episode's own random draws:
    :mod:`baselines.learners.seat_batch`).
    """

    def act(self, obs: np.ndarray) -> np.ndarray:
        """One action per observation row."""
        ...


class RowPolicy:
    """A per-observation callable (``obs -> int``) as a :class:`BatchPolicy`.

    Rows are acted on in world order, so a policy that draws random numbers
    draws them in another order than a lone env's rollout would.
    """

    def __init__(self, policy: Callable[[np.ndarray], int]) -> None:
        self.policy = policy

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The policy on each row."""
        return np.array([int(self.policy(row)) for row in obs], dtype=np.int64)


@dataclass(frozen=True)
class EpisodeResult:
    """How one episode ended.

    Attributes:
        seed: Its reset seed.
        outcome: The :class:`segswarm.Outcome` code (``infos["outcome"]``).
        steps: Control steps until the learner finished.
        progress: Fraction of the learner's initial distance to its goal
            covered at the end, clipped to [0, 1].
        ret: Undiscounted return.
        segregated: Fraction of steps the swarm was segregated (all pairs).
    """

    seed: int
    outcome: int
    steps: int
    progress: float
    ret: float = 0.0
    segregated: float = 0.0


def evaluate(
    policy: BatchPolicy,
    config: SegregationConfig,
    seeds: Sequence[int],
    *,
    worlds: int = WORLDS,
) -> list[EpisodeResult]:
    """Run ``policy`` in the learner's seat for one episode per seed.

    Args:
        policy: Batched policy (e.g. a :class:`RulePolicy`).
        config: The env config (one learner), e.g. ``task.config("train", setup)``.
        seeds: Reset seeds, one episode each (repeats allowed).
        worlds: Batched worlds at most.

    Returns:
        One result per seed, in the order of ``seeds``.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    b_ = min(worlds, len(seeds))
    begin = getattr(policy, "begin", None)
    venv = SegregationVectorEnv(b_, config)
    try:
        obs, info = venv.reset(seed=seeds[:b_])
        if begin is not None:
            for world in range(b_):
                begin(world, seeds[world])
        # Which queue entry each world is running (-1: done, idle).
        slot = list(range(b_))
        start = np.asarray(info["distance_to_goal"], dtype=np.float64).copy()
        steps = np.zeros(b_, dtype=np.int64)
        ret = np.zeros(b_, dtype=np.float64)
        seg = np.zeros(b_, dtype=np.int64)
        out: list[EpisodeResult | None] = [None] * len(seeds)
        nxt = b_
        while any(i >= 0 for i in slot):
            obs, rew, term, trunc, info = venv.step(policy.act(obs))
            steps += 1
            ret += rew
            ended = term | trunc
            # an ended world's info is its reset's: its last step's is final_info
            seg += np.where(
                ended, 0, np.asarray(info["swarm_segregated"], dtype=np.int64)
            )
            for b in np.flatnonzero(ended):
                i = slot[b]
                if i < 0:
                    continue  # an idle world's auto-reset episode: not ours
                final = info["final_info"]
                dist = float(final["distance_to_goal"][b])
                d0 = start[b]
                progress = float(np.clip((d0 - dist) / d0, 0.0, 1.0)) if d0 > 0 else 0.0
                seg[b] += int(final["swarm_segregated"][b])
                out[i] = EpisodeResult(
                    seeds[i],
                    int(final["outcome"][b]),
                    int(steps[b]),
                    progress,
                    float(ret[b]),
                    float(seg[b]) / max(int(steps[b]), 1),
                )
                ret[b] = 0.0
                seg[b] = 0
                if nxt < len(seeds):
                    # The world has just auto-reset (its scripted rows fresh,
                    # no step since): resetting it with a seed now starts that
                    # seed's episode exactly as a lone env would.
                    o2, i2 = venv.envs[b].reset(seed=seeds[nxt])
                    obs[b] = o2["learner_0"]
                    start[b] = float(i2["learner_0"]["distance_to_goal"])
                    steps[b] = 0
                    slot[b] = nxt
                    if begin is not None:
                        begin(b, seeds[nxt])
                    nxt += 1
                else:
                    slot[b] = -1
    finally:
        venv.close()
    assert all(r is not None for r in out)
    return [r for r in out if r is not None]


def summarise(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """Episodes, count per outcome name, success rate, mean progress, objective."""
    n = len(results)
    counts = dict.fromkeys(OUTCOME_NAMES[1:], 0)  # "running" never ends one
    for r in results:
        counts[Outcome(r.outcome).label] += 1
    success = counts["success"] / n if n else float("nan")
    progress = float(np.mean([r.progress for r in results])) if n else float("nan")
    return {
        "episodes": n,
        **counts,
        "success_rate": success,
        "mean_progress": progress,
        "mean_steps": float(np.mean([r.steps for r in results])) if n else 0.0,
        "objective": objective(results),
    }


def objective(results: Sequence[EpisodeResult]) -> float:
    """Success rate + :data:`PROGRESS_WEIGHT` × mean progress (higher is better)."""
    if not results:
        return float("nan")
    success = float(np.mean([r.outcome == Outcome.SUCCESS for r in results]))
    return success + PROGRESS_WEIGHT * float(np.mean([r.progress for r in results]))
