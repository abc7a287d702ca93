"""Decentralised evaluation of teams, and the scripted swarm scored on the same scenes.

Every algorithm is evaluated the same way: each learner acts from its own
observation (``obs (k, d) -> actions (k,)``), so trained teams, the
single-learner DDQN deployed to k seats (:func:`per_learner`) and the heuristics
are tested on the same seeded episodes. :func:`evaluate_scripted` scores the
purely scripted swarm on those scenes: the robots in the learners' seats are
judged each step by the env's own rule (:func:`segswarm.sim.outcomes.judge_robots`,
fed by the public sensor :func:`segswarm.sim.sensing.learner_sensor`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import segswarm
from baselines.scoring.outcomes import outcome_counts
from baselines.teams import Team, make_team_env
from segswarm.sim.metrics import group_goal_distance, is_segregated
from segswarm.sim.outcomes import Outcome, judge_robots
from segswarm.sim.sensing import learner_sensor

TeamPolicy = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TeamEpisode:
    """How one evaluation episode went for a team.

    Attributes:
        seed: The reset seed (the scene and the learners' seats).
        outcomes: Each learner's :class:`~segswarm.sim.outcomes.Outcome` code.
        steps: Control steps until the episode ended.
        returns: Each learner's undiscounted return.
        segregated: Fraction of steps the whole swarm was segregated.
        contacts: Contact onsets among all robots in the episode.
    """

    seed: int
    outcomes: tuple[int, ...]
    steps: int
    returns: tuple[float, ...]
    segregated: float
    contacts: int


def evaluate_team(
    policy: TeamPolicy,
    team: Team,
    episodes: int,
    *,
    seed: int = 0,
    **fields: Any,
) -> list[TeamEpisode]:
    """Run ``policy(obs (k, d)) -> actions (k,)`` for ``episodes`` seeded episodes.

    Episode i resets with ``seed + i``: every policy faces the same scenes and
    seats. A stochastic policy with a ``reseed(seed)`` method is reseeded with
    the episode's seed, so its draws in an episode do not depend on the length
    of the episodes before. ``fields`` override env config fields (sensing,
    teammates' policy...).
    """
    env = make_team_env(team, **fields)
    agents = env.possible_agents
    out = []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            if hasattr(policy, "reseed"):
                policy.reseed(seed + i)
            ret = np.zeros(len(agents))
            steps = seg = 0
            info: dict[str, Any] = {}
            while env.agents:
                live = env.live_agents
                act = np.asarray(policy(np.stack([obs[a] for a in agents])))
                obs, rew, _, _, info = env.step(
                    {a: int(act[j]) for j, a in enumerate(agents) if a in live}
                )
                ret += np.array([rew[a] for a in agents])
                steps += 1
                seg += int(
                    is_segregated(env.positions, env.groups, env.config.n_groups)
                )
            out.append(
                TeamEpisode(
                    seed=seed + i,
                    outcomes=tuple(int(info[a]["outcome"]) for a in agents),
                    steps=steps,
                    returns=tuple(float(x) for x in ret),
                    segregated=seg / max(steps, 1),
                    contacts=int(env.collisions_so_far),
                )
            )
    finally:
        env.close()
    return out


def scripted_outcomes(
    env: segswarm.SegregationEnv, robots: np.ndarray, running: np.ndarray
) -> np.ndarray:
    """The env's outcome rule applied to (scripted) ``robots`` at this step.

    The env's own judge (:func:`~segswarm.sim.outcomes.judge_robots`) on the
    inputs it uses for its learners: the pairs in contact during the step
    (``env.last_contacts``), the robots touching an obstacle
    (``env.last_obstacle_contacts``), the
    public sensor on this step's neighbour search (own-group mate within r2,
    sectors holding other groups), and whether each robot's group has arrived.
    Robots not ``running`` get ``RUNNING`` (0).
    """
    cfg = env.config
    robots = np.asarray(robots, dtype=np.intp)
    sensed = learner_sensor(robots, env.groups, env.neighbors, cfg.r1, cfg.n_sectors)
    out = judge_robots(
        robots,
        env.groups,
        contacts=env.last_contacts,
        obstacle_contacts=env.last_obstacle_contacts,
        has_mate=sensed.has_mate,
        other_sectors=sensed.other_sectors,
        group_goal_distance=group_goal_distance(env.positions, env.groups, env.goals),
        r2=cfg.r2,
        n_sectors=cfg.n_sectors,
    )
    return np.where(np.asarray(running, dtype=bool), out, Outcome.RUNNING)


def evaluate_scripted(
    team: Team, episodes: int, *, seed: int = 0, **fields: Any
) -> list[TeamEpisode]:
    """The purely scripted swarm on the scenes of :func:`evaluate_team`.

    For each seed the team env is reset to draw the scene and the learners'
    seats; a swarm with no learner then starts from that scene, and the robots
    in those seats are scored by :func:`scripted_outcomes` each step until each
    one's first outcome (or the timeout). The swarm's generator starts where
    the team env's does after its reset, so the scripted robots' noise begins
    alike. Returns are not defined (0).
    """
    seat_env = make_team_env(team, **fields)
    env = segswarm.parallel_env(
        **{
            **team.env_fields(),
            **fields,
            "n_learners": 0,
            "learner_placement": "random",
        }
    )
    out = []
    try:
        out = _score_scripted(seat_env, env, episodes, seed)
    finally:
        seat_env.close()
        env.close()
    return out


def _score_scripted(
    seat_env: segswarm.SegregationEnv,
    env: segswarm.SegregationEnv,
    episodes: int,
    seed: int,
) -> list[TeamEpisode]:
    out = []
    for i in range(episodes):
        seat_env.reset(seed=seed + i)
        robots = seat_env.learner_robots
        env.reset(
            seed=seed + i,
            options={
                "positions": seat_env.positions,
                "groups": seat_env.groups,
                "goals": seat_env.goals,
            },
        )
        env.np_random.bit_generator.state = seat_env.np_random.bit_generator.state
        result = np.zeros(len(robots), dtype=np.int64)
        running = np.ones(len(robots), dtype=bool)
        steps = seg = 0
        while running.any() and steps < env.config.max_steps:
            env.step({})
            steps += 1
            seg += int(is_segregated(env.positions, env.groups, env.config.n_groups))
            now = scripted_outcomes(env, robots, running)
            result = np.where(running & (now > 0), now, result)
            running &= now == 0
        result[running] = Outcome.TIMEOUT
        out.append(
            TeamEpisode(
                seed=seed + i,
                outcomes=tuple(int(x) for x in result),
                steps=steps,
                returns=tuple(0.0 for _ in robots),
                segregated=seg / max(steps, 1),
                contacts=int(env.collisions_so_far),
            )
        )
    return out


def summarise_team(records: Sequence[TeamEpisode]) -> dict[str, Any]:
    """Outcome counts over learner-episodes, the team success rate, swarm means."""
    codes = (
        np.array([r.outcomes for r in records], dtype=np.int64)
        if records
        else np.zeros((0, 0), dtype=np.int64)
    )
    n = codes.size
    out: dict[str, Any] = {"episodes": len(records), "learner_episodes": int(n)}
    out.update(outcome_counts(codes))
    out["success_rate"] = out["success"] / n if n else float("nan")
    out["team_success"] = (
        float(np.mean(np.all(codes == Outcome.SUCCESS, axis=1)))
        if len(records)
        else float("nan")
    )
    for key in ("steps", "segregated", "contacts"):
        vals = [getattr(r, key) for r in records]
        out[f"mean_{key}"] = float(np.mean(vals)) if vals else float("nan")
    rets = [x for r in records for x in r.returns]
    out["mean_return"] = float(np.mean(rets)) if rets else float("nan")
    return out


def per_learner(policy: Callable[[np.ndarray], int]) -> TeamPolicy:
    """Deploy a single-learner policy ``obs -> action`` to every seat."""

    def team_policy(obs: np.ndarray) -> np.ndarray:
        return np.array([policy(o) for o in obs], dtype=np.int64)

    return team_policy
