"""Team evaluation and the scripted seats' outcomes, on constructed scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.scoring.team_evaluate import (
    TeamEpisode,
    evaluate_scripted,
    evaluate_team,
    per_learner,
    scripted_outcomes,
    summarise_team,
)
from baselines.teams import Team, make_team_env
from segswarm.sim.outcomes import Outcome

TEAM = Team.parse("5x2/k2/one-group")  # learners: robots 0 and 1 of group 0
GOALS = np.array([[40.0, 40.0], [-40.0, -40.0]])


def far():
    """Every robot far from every other one and from the goals."""
    return np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)


def scene(kind):
    """(positions, the learners' actions, their expected outcomes at step 1)."""
    pos = far()
    goal = 8
    if kind == "success":  # group 0 gathered on its goal
        pos[:5] = GOALS[0] + [
            (0.0, 0.0),
            (0.4, 0.0),
            (0.0, 0.4),
            (-0.4, 0.0),
            (0, -0.4),
        ]
        return pos, [goal, goal], [Outcome.SUCCESS] * 2
    if kind == "collision":  # the two learners charge each other
        pos[0], pos[1], pos[2] = (0.0, 0.0), (0.3, 0.0), (0.0, 0.8)
        return pos, [4, 0], [Outcome.COLLISION] * 2
    if kind == "lost":  # nobody within r2 of either learner
        return pos, [goal, goal], [Outcome.LOST] * 2
    if kind == "captured":  # learner 0 ringed by group 1, learner 1 with mates
        pos[0] = (0.0, 0.0)
        for i, a in enumerate(np.linspace(0, 2 * np.pi, 5, endpoint=False)):
            pos[5 + i] = (np.cos(a), np.sin(a))
        pos[1:5] = [(20.0 + 0.4 * i, 20.0) for i in range(4)]
        return pos, [goal, goal], [Outcome.CAPTURED, Outcome.RUNNING]
    assert kind == "running"  # both with their group, far from the goal
    pos[:5] = [(20.0 + 0.4 * i, 20.0) for i in range(5)]
    return pos, [goal, goal], [Outcome.RUNNING] * 2


@pytest.mark.parametrize(
    "kind", ["success", "collision", "lost", "captured", "running"]
)
def test_scripted_outcomes_judge_seats_as_the_env_judges_learners(kind):
    pos, actions, want = scene(kind)
    env = make_team_env(TEAM)
    env.reset(
        seed=0, options={"positions": pos, "goals": GOALS, "learner_robots": [0, 1]}
    )
    _, _, _, _, info = env.step(dict(zip(env.possible_agents, actions, strict=True)))
    robots = env.learner_robots
    got = scripted_outcomes(env, robots, np.array([True, True]))
    assert got.tolist() == [int(w) for w in want]
    assert [info[a]["outcome"] for a in env.possible_agents] == got.tolist()
    # A seat that already finished is not judged again.
    assert scripted_outcomes(env, robots, np.array([False, True]))[0] == 0


def test_scripted_rules_agree_with_the_env_on_random_learners():
    env = make_team_env(Team.parse("5x2/k2/one-per-group"), max_steps=300)
    rng = np.random.default_rng(1)
    seen = set()
    for ep in range(4):
        env.reset(seed=ep)
        robots = env.learner_robots
        while env.agents:
            live = env.live_agents
            running = np.array([a in live for a in env.possible_agents])
            _, _, _, trunc, info = env.step({a: int(rng.integers(9)) for a in live})
            mine = scripted_outcomes(env, robots, running)
            for j, a in enumerate(env.possible_agents):
                if running[j] and not trunc[a]:
                    assert mine[j] == info[a]["outcome"], (ep, a)
                    seen.add(int(mine[j]))
    assert {0, Outcome.LOST} <= seen


def test_scripted_swarm_reaches_goals_on_the_same_scenes():
    team = Team.parse("5x2/k2/one-per-group")
    records = evaluate_scripted(team, 3, seed=0)
    assert [r.seed for r in records] == [0, 1, 2]
    s = summarise_team(records)
    assert s["learner_episodes"] == 6
    assert s["success"] >= 5 and s["mean_contacts"] <= 1
    assert all(r.returns == (0.0, 0.0) for r in records)


def test_summary_counts_each_learners_outcome_in_its_column():
    def ep(*codes):
        return TeamEpisode(0, tuple(codes), 10, (0.5,) * len(codes), 1.0, 2)

    s = summarise_team(
        [
            ep(Outcome.SUCCESS, Outcome.COLLISION),
            ep(Outcome.LOST, Outcome.CAPTURED),
            ep(Outcome.TIMEOUT, Outcome.SUCCESS),
            ep(Outcome.SUCCESS, Outcome.SUCCESS),
        ]
    )
    assert (s["episodes"], s["learner_episodes"]) == (4, 8)
    counts = {k: s[k] for k in ("success", "collision", "lost", "captured", "timeout")}
    assert counts == {
        "success": 4,
        "collision": 1,
        "lost": 1,
        "captured": 1,
        "timeout": 1,
    }
    assert s["success_rate"] == 0.5
    assert s["team_success"] == 0.25  # only the last episode: every learner arrived
    assert (s["mean_steps"], s["mean_contacts"], s["mean_return"]) == (10, 2, 0.5)
    assert math.isnan(summarise_team([])["success_rate"])


def test_goal_seeking_team_is_scored_per_learner_as_the_env_reports():
    team = Team.parse("5x2/k2")
    records = evaluate_team(per_learner(lambda o: 8), team, 3, seed=0)
    # The same episodes stepped by hand: every learner's final outcome, once.
    env = make_team_env(team)
    for i, rec in enumerate(records):
        env.reset(seed=i)
        final = {}
        while env.agents:
            live = env.live_agents
            _, _, term, trunc, info = env.step(dict.fromkeys(live, 8))
            final.update({a: info[a]["outcome"] for a in live if term[a] or trunc[a]})
        assert rec.outcomes == tuple(final[a] for a in env.possible_agents)
        assert rec.steps == env.step_count
    s = summarise_team(records)
    codes = [c for r in records for c in r.outcomes]
    assert s["learner_episodes"] == 6 == len(codes)
    assert s["success"] == codes.count(Outcome.SUCCESS)
    assert s["lost"] == codes.count(Outcome.LOST)
    assert s["success_rate"] == pytest.approx(s["success"] / 6)
