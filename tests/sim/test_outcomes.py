"""One constructed scene per outcome, and the rule's priorities, by hand.

Every scene is set with reset options (``positions``, ``groups``, ``goals``,
``learner_robots``) on the default sizes: robot radius 0.1, r1 = 0.5, r2 = 1.5,
speed 1 m/s, dt = 0.1 s, so a robot moves at most 0.1 m in the one step each
scene runs. Robots a scene does not use wait 5 m apart far away (out of
everyone's r2), and groups are robots 0-4 (group 0) and 5-9 (group 1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import segswarm
from segswarm.sim.outcomes import (
    FAILURES,
    OUTCOMES,
    TERMINAL,
    Outcome,
    captured_threshold,
    is_failure,
    is_terminal,
    judge,
    reward,
)

Q = 8
GOAL = Q  # the action straight to the goal
FAR_GOALS = np.array([[100.0, 100.0], [-100.0, 100.0]])


def far(n=10):
    return np.stack([60.0 + 5.0 * np.arange(n), np.full(n, -60.0)], axis=1)


def polar(dist, deg, centre=(0.0, 0.0)):
    a = math.radians(deg)
    return (centre[0] + dist * math.cos(a), centre[1] + dist * math.sin(a))


def run_one_step(pos, learners, actions, goals=FAR_GOALS, **kw):
    env = segswarm.parallel_env(n_learners=len(learners), **kw)
    env.reset(
        seed=0,
        options={"positions": pos, "goals": goals, "learner_robots": learners},
    )
    return env, env.step(dict(zip(env.agents, actions, strict=True)))


def test_success_group_mean_distance_below_r2():
    # Group 0 on a line 0.5 m apart centred on its goal: mean distance to it
    # (1 + 0.5 + 0 + 0.5 + 1) / 5 = 0.6 < r2, and it changes by at most 0.1.
    pos = far()
    pos[0:5] = [(x, 0.0) for x in (-1.0, -0.5, 0.0, 0.5, 1.0)]
    goals = np.array([[0.0, 0.0], [100.0, 100.0]])
    _, (_, rew, term, trunc, info) = run_one_step(pos, [0], [GOAL], goals)
    i = info["learner_0"]
    assert i["outcome"] == Outcome.SUCCESS
    assert rew["learner_0"] == 1.0 and term["learner_0"] and not trunc["learner_0"]
    assert abs(i["group_distance_to_goal"] - 0.6) <= 0.1


def test_collision_head_on():
    # Learners 0 (group 0) and 5 (group 1) 0.3 m apart on the 22.5° line, each
    # with a mate 0.6 m behind it, driving at each other (sector 4's centre is
    # 22.5°, sector 0's is -157.5°): closing at 2 m/s for 0.1 s they end up
    # closer than 0.1 m apart without contact forces, so the discs (0.2 m)
    # touch during the step.
    pos = far()
    pos[0], pos[1] = (0.0, 0.0), polar(0.6, 202.5)
    pos[5], pos[6] = polar(0.3, 22.5), polar(0.9, 22.5)
    env, (_, rew, term, _, info) = run_one_step(pos, [0, 5], [4, 0])
    for a in ("learner_0", "learner_1"):
        assert info[a]["outcome"] == Outcome.COLLISION and rew[a] == -1.0 and term[a]
    assert [0, 5] in env.last_contacts.tolist()


def test_lost_no_mate_within_r2():
    # Learner 0 alone at the origin: its nearest mate (robot 1) is 60+ m away.
    pos = far()
    pos[0] = (0.0, 0.0)
    _, (_, rew, term, _, info) = run_one_step(pos, [0], [0])
    assert info["learner_0"]["outcome"] == Outcome.LOST
    assert rew["learner_0"] == -1.0 and term["learner_0"]


@pytest.mark.parametrize(("others", "want"), [(4, Outcome.CAPTURED), (3, Outcome.LOST)])
def test_captured_needs_half_the_sectors(others, want):
    # Lost, with other-group robots 1 m away at 22.5° + 90°k: the centres of
    # sectors 4, 6, 0 and 2. Moving 0.1 m keeps each within r2 and inside its
    # 45°-wide sector (0.39 m of arc on either side). 4 of 8 sectors: captured;
    # 3: lost.
    pos = far()
    pos[0] = (0.0, 0.0)
    for k in range(others):
        pos[5 + k] = polar(1.0, 22.5 + 90 * k)
    _, (_, rew, _, _, info) = run_one_step(pos, [0], [GOAL])
    assert info["learner_0"]["outcome"] == want and rew["learner_0"] == -1.0


def test_timeout_at_max_steps():
    # Running on (a mate 0.5 m away, the goal far): with max_steps = 1 the one
    # step truncates; the shaping reward r/ω is then 1/1 for getting closer.
    pos = far()
    pos[0], pos[1] = (0.0, 0.0), (-0.5, 0.0)
    env, (_, rew, term, trunc, info) = run_one_step(pos, [0], [GOAL], max_steps=1)
    assert info["learner_0"]["outcome"] == Outcome.TIMEOUT
    assert trunc["learner_0"] and not term["learner_0"] and rew["learner_0"] == 1.0
    assert env.episode_over


def priority_scene(collide):
    # Learner 0's group sits on its goal (mates at 0.5 m around (5, 0)) while
    # the learner is 5 m away: group mean distance (5 + 4 * 0.5) / 5 = 1.4 <
    # r2 (success holds), no mate within r2 (lost holds). With `collide`, a
    # group-1 learner 0.3 m away drives into it head-on (collision holds).
    pos = far()
    pos[0] = (0.0, 0.0)
    for k in range(4):
        pos[1 + k] = polar(0.5, 90 * k, centre=(5.0, 0.0))
    goals = np.array([[5.0, 0.0], [100.0, 100.0]])
    if collide:
        pos[5] = polar(0.3, 22.5)
        return run_one_step(pos, [0, 5], [4, 0], goals)
    # The learner heads to the goal; each mate moves at most 0.1 m, so the mean
    # distance grows by at most 4 * 0.1 / 5 = 0.08 and stays below r2.
    return run_one_step(pos, [0], [GOAL], goals)


def test_lost_beats_success():
    _, (_, _, _, _, info) = priority_scene(collide=False)
    assert info["learner_0"]["outcome"] == Outcome.LOST
    assert info["learner_0"]["group_distance_to_goal"] < 1.5  # success held too


def test_collision_beats_lost_and_success():
    _, (_, _, _, _, info) = priority_scene(collide=True)
    assert info["learner_0"]["outcome"] == Outcome.COLLISION
    assert info["learner_0"]["group_distance_to_goal"] < 1.5


# -- the rule itself, on arrays -----------------------------------------------


def test_judge_every_combination_by_priority():
    rows = []  # (contact, obstacle, mate, other sectors, arrived) -> expected
    for contact in (False, True):
        for wall in (False, True):
            for mate in (False, True):
                for sectors in (0, 3, 4, 8):
                    for arrived in (False, True):
                        if contact:
                            want = Outcome.COLLISION
                        elif wall:
                            want = Outcome.OBSTACLE
                        elif not mate:
                            want = Outcome.CAPTURED if sectors >= 4 else Outcome.LOST
                        else:
                            want = Outcome.SUCCESS if arrived else Outcome.RUNNING
                        rows.append((contact, wall, mate, sectors, arrived, int(want)))
    arr = np.array(rows)
    kw = dict(
        in_contact=arr[:, 0].astype(bool),
        has_mate=arr[:, 2].astype(bool),
        other_sectors=arr[:, 3],
        group_arrived=arr[:, 4].astype(bool),
        n_sectors=8,
    )
    got = judge(**kw, obstacle_contact=arr[:, 1].astype(bool))
    assert got.dtype == np.int64 and got.tolist() == arr[:, 5].tolist()
    # Without obstacle contacts (the empty map) the rule is the one before.
    free = arr[:, 1] == 0
    assert judge(**kw)[free].tolist() == arr[free, 5].tolist()


@pytest.mark.parametrize(("q", "want"), [(8, 4), (7, 4), (1, 1), (12, 6)])
def test_captured_threshold_is_half_rounded_up(q, want):
    assert captured_threshold(q) == want


def test_reward_rule():
    o = np.array([0, 0, 0, 1, 2, 3, 4, 5, 6])
    delta = np.array([-0.1, 0.1, 0.0, 0.3, -0.1, -0.1, -0.1, -0.1, -0.1])
    got = reward(o, delta, reward_scale=2.0, max_steps=100)
    # running: +-r/ω by the sign of the change, 0 if none; success +r;
    # collision, lost, captured, obstacle -r; a timeout row is shaped like running.
    assert got.tolist() == [0.02, -0.02, 0.0, 2.0, -2.0, -2.0, -2.0, 0.02, -2.0]


def test_outcome_codes_and_sets():
    assert OUTCOMES == (
        "running",
        "success",
        "collision",
        "lost",
        "captured",
        "timeout",
        "obstacle",
    )
    assert [int(o) for o in Outcome] == [0, 1, 2, 3, 4, 5, 6]
    want = {Outcome.COLLISION, Outcome.LOST, Outcome.CAPTURED, Outcome.OBSTACLE}
    assert want == FAILURES
    assert {Outcome.SUCCESS} | FAILURES == TERMINAL
    assert Outcome.CAPTURED.is_failure and not Outcome.TIMEOUT.terminates
    assert Outcome.SUCCESS.label == "success"
    codes = np.arange(7)
    assert is_failure(codes).tolist() == [0, 0, 1, 1, 1, 0, 1]
    assert is_terminal(codes).tolist() == [0, 1, 1, 1, 1, 0, 1]
