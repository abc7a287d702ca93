"""The heuristics on hand-built observations (no torch needed)."""

import numpy as np
import pytest

from baselines.scoring.heuristics import (
    FollowGroupPolicy,
    GoalPolicy,
    RandomPolicy,
    applicable,
    make_heuristic,
)

Q = 8


def obs(ring1=None, ring2=None):
    s = np.zeros(2 * Q, dtype=np.float32)
    for j, v in (ring1 or {}).items():
        s[j] = v
    for j, v in (ring2 or {}).items():
        s[Q + j] = v
    return s


@pytest.mark.parametrize(
    ("ring1", "ring2", "expected"),
    [
        ({}, {}, Q),  # nobody sensed: go to the goal
        ({}, {3: 2}, 3),  # two mates in the ring, sector 3
        ({1: 1}, {5: 2}, 5),  # 2 beats 1
        ({2: 1}, {2: 1, 6: 1}, 2),  # disc and ring of one sector add up
        ({4: -3}, {4: 2}, Q),  # net negative: only other groups there
        ({0: -1, 7: -2}, {}, Q),  # only other groups anywhere
        ({}, {1: 2, 6: 2}, 1),  # ties go to the lowest sector
    ],
)
def test_follow_picks_the_sector_with_most_own_group_robots(ring1, ring2, expected):
    assert FollowGroupPolicy(Q)(obs(ring1, ring2)) == expected


def test_follow_reads_only_the_sector_counts_of_paper_goal():
    o = np.concatenate([obs({}, {2: 1}), [1.0, 0.0, 7.0]]).astype(np.float32)
    assert FollowGroupPolicy(Q)(o) == 2


def test_goal_policy_is_always_action_q():
    assert GoalPolicy(Q)(obs({1: 5}, {2: 3})) == Q


def test_random_policy_is_seeded_and_covers_every_action():
    a = [RandomPolicy(Q, seed=3)(obs()) for _ in range(1)]
    p1, p2 = RandomPolicy(Q, seed=3), RandomPolicy(Q, seed=3)
    seq1 = [p1(obs()) for _ in range(200)]
    seq2 = [p2(obs()) for _ in range(200)]
    assert seq1 == seq2
    assert set(seq1) == set(range(Q + 1))
    assert a[0] == seq1[0]


def test_make_heuristic_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown heuristic"):
        make_heuristic("greedy")


# -- the floor family beyond follow ------------------------------------------------


def goal_obs(s, direction):
    """``s`` with a paper+goal tail: unit vector towards ``direction`` degrees."""
    a = np.radians(direction)
    return np.concatenate([s, [np.cos(a), np.sin(a), 5.0]]).astype(np.float32)


def test_follow_goal_follows_only_two_or_more_mates():
    blend = make_heuristic("follow-goal")
    assert blend(obs({}, {3: 1})) == Q  # one mate: not enough, the goal action
    assert blend(obs({}, {3: 2})) == 3
    assert make_heuristic("follow")(obs({}, {3: 1})) == 3


@pytest.mark.parametrize(
    ("action_set", "observation", "want"),
    [
        ("sectors+goal", "paper", Q),
        ("sectors", "paper+goal", 6),  # goal at 100 deg: sector 6 is 112.5
        ("sectors+stay", "paper+goal", 6),
    ],
)
def test_goal_move_without_the_goal_action_heads_for_the_goal_sector(
    action_set, observation, want
):
    o = goal_obs(obs(), 100.0) if observation == "paper+goal" else obs()
    policy = make_heuristic("goal", action_set=action_set, observation=observation)
    assert policy(o) == want


def test_goal_is_not_applicable_without_goal_knowledge():
    assert applicable("goal", "sectors+goal", "paper")
    assert not applicable("goal", "sectors", "paper")
    assert applicable("keeper", "sectors", "paper")
    with pytest.raises(ValueError, match="goal heuristic needs"):
        make_heuristic("goal", action_set="sectors")


def test_follow_falls_back_to_stay_or_to_the_least_hostile_sector():
    nobody_own = obs({2: -1}, {5: -3})
    assert make_heuristic("follow", action_set="sectors+stay")(nobody_own) == Q
    # No goal, no stay: the best sector all the same (score 0 beats -1, -3).
    assert make_heuristic("follow", action_set="sectors")(nobody_own) == 0


def test_random_covers_the_action_set():
    p = RandomPolicy(Q, seed=0, action_set="sectors")
    assert {p(obs()) for _ in range(300)} == set(range(Q))


@pytest.mark.parametrize(
    ("ring1", "ring2", "kwargs", "expected"),
    [
        # 1. dodge: another group's robot in sector 4 of the disc (centre
        # 22.5 deg): away is sector 0 (-157.5), the best of the sectors within
        # 90 deg of away, unless a mate makes a neighbour of it better.
        ({4: -1}, {}, {}, 0),
        ({4: -1}, {1: 2}, {}, 1),
        # 2. inside the group, nothing hostile near: the goal action ...
        ({2: 1}, {5: 3}, {}, Q),
        # ... without one, the best ring sector whose disc is free of mates.
        ({2: 1}, {2: 4, 5: 3}, {"action_set": "sectors"}, 5),
        # 3. mates only in the ring: rejoin the best of them.
        ({}, {1: 1, 6: 2}, {}, 6),
        # 4. nobody: the goal action (or stay, without one).
        ({}, {}, {}, Q),
        ({}, {}, {"action_set": "sectors+stay"}, Q),
    ],
)
def test_keeper_rule_by_case(ring1, ring2, kwargs, expected):
    assert make_heuristic("keeper", **kwargs)(obs(ring1, ring2)) == expected


def test_keeper_prefers_mates_towards_the_goal_when_it_sees_the_goal():
    # Two ring sectors with one mate each; the goal at 112.5 deg (sector 6).
    o = goal_obs(obs({}, {1: 1, 6: 1}), 112.5)
    assert make_heuristic("keeper", observation="paper+goal")(o) == 6
    assert make_heuristic("keeper")(obs({}, {1: 1, 6: 1})) == 1


def test_keeper_surrounded_stays_if_it_can():
    everywhere = obs(dict.fromkeys(range(Q), -1))
    assert make_heuristic("keeper", action_set="sectors+stay")(everywhere) == Q


def obs_on_map(ring2, near, goal=None):
    """A "+obstacles" observation: counts, optionally the goal, q obstacle values."""
    parts = [obs(None, ring2)]
    if goal is not None:
        parts.append(np.array([*goal, 5.0], dtype=np.float32))
    parts.append(np.asarray(near, dtype=np.float32))
    return np.concatenate(parts)


def test_heuristics_steer_clear_of_a_blocked_sector():
    # follow wants sector 2 (two mates in the ring there); an obstacle at 0.2 r2
    # in sector 2 (< CLEARANCE = 1/3) blocks it. Sectors 1 and 3 are 45° off
    # and free: the tie goes to the lower one, 1.
    near = np.ones(Q)
    near[2] = 0.2
    policy = make_heuristic("follow", Q, observation="paper+obstacles")
    assert policy.choose(obs_on_map({2: 2}, near)) == 2
    assert policy(obs_on_map({2: 2}, near)) == 1
    near[1] = 0.3  # sector 1 blocked too: 3 is the nearest free one
    assert policy(obs_on_map({2: 2}, near)) == 3
    near[2] = 0.5  # far enough: sector 2 again
    assert policy(obs_on_map({2: 2}, near)) == 2
    # Every sector blocked: the wanted move is kept.
    assert policy(obs_on_map({2: 2}, np.full(Q, 0.1))) == 2


def test_the_goal_move_counts_as_a_move_along_the_goal_direction():
    # Goal along sector 5's centre; sector 5 blocked -> the nearest free
    # sector by angle (4 and 6 tie at 45°: 4). Free -> action q.
    q_units = np.array([[np.cos(a), np.sin(a)] for a in
                        np.pi / Q + np.arange(Q) * 2 * np.pi / Q - np.pi])  # fmt: skip
    near = np.ones(Q)
    goal = make_heuristic("goal", Q, observation="paper+goal+obstacles")
    assert goal(obs_on_map({}, near, q_units[5])) == Q
    near[5] = 0.1
    assert goal(obs_on_map({}, near, q_units[5])) == 4
    # Without the goal in the observation the goal move cannot be checked: kept.
    assert (
        make_heuristic("goal", Q, observation="paper+obstacles")(obs_on_map({}, near))
        == Q
    )


def test_near_obstacles_are_ignored_without_the_obstacle_observation():
    # The same counts, read as "paper" (the last q values are not obstacles
    # there): follow takes sector 2 whatever comes after the counts; read as
    # "paper+obstacles" with sector 2 blocked it turns to sector 1.
    near = np.ones(Q)
    near[2] = 0.1
    o = obs_on_map({2: 2}, near)
    assert make_heuristic("follow", Q)(o[: 2 * Q]) == 2
    assert make_heuristic("follow", Q, observation="paper+obstacles")(o) == 1
    # Free sectors everywhere: the obstacle observation changes nothing.
    free = obs_on_map({5: 1, 6: 3}, np.ones(Q))
    for name, want in (("follow", 6), ("follow-goal", 6), ("goal", Q)):
        assert make_heuristic(name, Q, observation="paper+obstacles")(free) == want
