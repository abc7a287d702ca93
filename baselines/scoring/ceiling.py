"""The ceiling: the scripted swarm's own policy driving the learner's robot.

A task's ceiling at a setup is how often the learner's seat succeeds when the
scripted policy itself drives it, judged by the same outcome rule, on the same
seeded episodes as the learner and the heuristics. The seat stays a learner's
seat for everyone else: the other robots treat it as the task's switches say
(``learner_avoidance``, ``learner_in_group``, ``learner_in_others``), so a
ceiling under ``learner_avoidance="none"`` is measured among robots that ignore
the seat. Only the seat's velocity changes: its row of the scripted policy's
output (:meth:`segswarm.episode.Episode.scripted_velocities`: preferred
velocity, then ORCA, with the responsibility of
:func:`segswarm.policies.base.orca_responsibility` for a seat), commanded
directly (``discrete=False``) or snapped to the nearest action of the task's
action set (``discrete=True``: a policy over the learner's own actions that a
learner could in principle match, reading privileged state).

The env's step core runs every stage (``Episode``: command, advance, judge,
finish) as ``env.step`` does, so outcomes, rewards and the timeout are the
env's own. :func:`baselines.scoring.team_evaluate.evaluate_scripted` is the older,
multi-learner cousin: it scores the seats of a swarm with no learner at all,
where the other robots treat the seat as an ordinary scripted robot.

Example::

    python -m baselines ceiling --setup 10x3 --episodes 10 --task paper
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

import segswarm
from baselines.common import Setup
from baselines.scoring.evaluate import EpisodeRecord, summarise
from segswarm.episode import Episode


def nearest_actions(
    ep: Episode, learners: np.ndarray, velocities: np.ndarray
) -> np.ndarray:
    """(j,) the action of each learner whose velocity is nearest ``velocities``."""
    n_act = ep.config.n_actions
    rows = np.repeat(learners, n_act)
    acts = np.tile(np.arange(n_act), len(learners))
    cand = ep.learner_velocities(rows, acts).reshape(len(learners), n_act, 2)
    gap = np.linalg.norm(cand - velocities[:, None, :], axis=2)
    return np.argmin(gap, axis=1).astype(np.intp)


def run_seat_episode(
    env: segswarm.SegregationEnv,
    seed: int,
    *,
    discrete: bool = False,
    options: dict[str, Any] | None = None,
) -> EpisodeRecord:
    """One episode of ``env`` (one learner) with the scripted policy in the seat.

    ``options`` are ``reset`` options (a constructed scene).
    """
    if env.config.num_learners != 1:
        raise ValueError("the ceiling evaluator drives exactly one learner's seat")
    env.reset(seed=seed, options=options)
    ep = env.episode
    ret, steps, seg = 0.0, 0, 0
    outcome = 0
    while not ep.over:
        learners = np.flatnonzero(ep.active)
        scripted = ep.scripted_velocities()
        wanted = scripted[ep.learner_robots[learners]]
        if discrete:
            verdict = ep.step(
                scripted, learners, nearest_actions(ep, learners, wanted)
            ).verdict
        else:
            vel = ep.command(scripted, learners, np.zeros(len(learners), np.intp))
            vel[ep.learner_robots[learners]] = wanted
            ep.advance(vel)
            verdict = ep.judge(learners)
            ep.finish(verdict)
        ret += float(verdict.rewards.sum())
        steps += 1
        seg += ep.swarm_segregated()
        outcome = int(verdict.outcomes[0])
    return EpisodeRecord(
        seed=seed, outcome=outcome, steps=steps, ret=ret, segregated=seg / max(steps, 1)
    )


def evaluate_ceiling(
    setup: Setup,
    episodes: int,
    *,
    seed: int = 0,
    discrete: bool = False,
    **fields: Any,
) -> list[EpisodeRecord]:
    """The seat driven by the scripted policy for ``episodes`` seeded episodes.

    Episode i resets with ``seed + i``, as :func:`baselines.scoring.evaluate.evaluate`
    does, so the ceiling faces the learner's and the heuristics' scenes.
    ``fields`` are env fields (``task=...``, ``split=...`` and config fields).
    """
    env = segswarm.parallel_env(**{**setup.env_fields(), **fields})
    try:
        return [
            run_seat_episode(env, seed + i, discrete=discrete) for i in range(episodes)
        ]
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: the ceiling of a task (or of config fields) on one setup."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--setup", default="5r×2g", help="ROBOTSr×GROUPSg (default 5r×2g)"
    )
    parser.add_argument("--episodes", type=int, default=20, help="K (default 20)")
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed")
    parser.add_argument("--task", default=None, help="a task of segswarm.tasks")
    parser.add_argument("--split", default="test", help="the task's split")
    parser.add_argument(
        "--discrete", action="store_true", help="snap to the nearest action"
    )
    parser.add_argument(
        "--env", default="{}", help="more env config fields, as JSON (default {})"
    )
    args = parser.parse_args(argv)
    fields = json.loads(args.env)
    if args.task:
        fields.update(task=args.task, split=args.split)
    records = evaluate_ceiling(
        Setup.from_input(args.setup),
        args.episodes,
        seed=args.seed,
        discrete=args.discrete,
        **fields,
    )
    json.dump(summarise(records), sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
