r"""Whom do learners collide with? Another learner, or a scripted robot.

Runs a trained team (any MARL checkpoint) for K seeded episodes and classifies
every learner whose episode ended in a collision by its nearest robot at that
step (the one it touched): a learner or a scripted robot. Example::

    python -m baselines collisions --team 5x2/k4/one-per-group \
        --checkpoint results/marl/checkpoints/marl-iql-5x2_k4_one-per-group-r0.pt
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from baselines.scoring.team_evaluate import TeamPolicy
from baselines.teams import Team, make_team_env
from segswarm.sim.outcomes import Outcome


def collision_partners(
    policy: TeamPolicy,
    team: Team,
    episodes: int,
    *,
    seed: int = 0,
    options: dict[str, Any] | None = None,
    **fields: Any,
) -> dict[str, int]:
    """Counts of learner collisions by partner: ``{"learner": .., "scripted": ..}``.

    Episode i resets with ``seed + i`` (and ``options``, for constructed
    scenes). A collision is counted once per learner that ended with it (two
    learners touching count twice).
    """
    env = make_team_env(team, **fields)
    counts = {"learner": 0, "scripted": 0, "episodes": episodes}
    agents = env.possible_agents
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i, options=options)
            if hasattr(policy, "reseed"):
                policy.reseed(seed + i)
            learners = set(env.learner_robots.tolist())
            while env.agents:
                live = env.live_agents
                act = np.asarray(policy(np.stack([obs[a] for a in agents])))
                obs, _, _, _, info = env.step(
                    {a: int(act[j]) for j, a in enumerate(agents) if a in live}
                )
                pos = env.positions
                for a in live:
                    if info[a]["outcome"] != Outcome.COLLISION:
                        continue
                    r = info[a]["robot_index"]
                    d = np.linalg.norm(pos - pos[r], axis=1)
                    d[r] = np.inf
                    partner = int(np.argmin(d))
                    counts["learner" if partner in learners else "scripted"] += 1
    finally:
        env.close()
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the counts as JSON."""
    from baselines.learners.nets import load_team_policy

    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--checkpoint", required=True, help="a MARL checkpoint .pt")
    parser.add_argument("--team", required=True, help="SETUP/kK/PLACEMENT")
    parser.add_argument("--episodes", type=int, default=30, help="K (default 30)")
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed")
    args = parser.parse_args(argv)
    policy = load_team_policy(args.checkpoint)
    print(
        json.dumps(
            collision_partners(
                policy,
                Team.parse(args.team),
                args.episodes,
                seed=args.seed,
                observation=policy.observation,
            )
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
