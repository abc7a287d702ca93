"""The heuristics on hand-built observations (no torch needed)."""

import numpy as np
import pytest

from baselines.heuristics import (
    FollowGroupPolicy,
    GoalPolicy,
    RandomPolicy,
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
