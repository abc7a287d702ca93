"""The learners' actions (segswarm.actions): what each does, and checking them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from segswarm.actions import (
    action_count,
    action_velocities,
    parse_action,
    parse_actions,
    sector_directions,
)


def test_sector_directions_are_the_sector_centres():
    d = sector_directions(8)
    angles = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    np.testing.assert_allclose(angles, -157.5 + 45 * np.arange(8), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)


def test_action_velocities():
    d = sector_directions(4)  # -135, -45, 45, 135 degrees
    to_goal = np.array([[3.0, 4.0], [3.0, 4.0], [0.0, 0.0]])
    v = action_velocities(np.array([1, 4, 4]), to_goal, d, 2.0)
    s = math.sqrt(0.5)
    # sector 1 at speed 2; the goal at (3, 4): 2 * (0.6, 0.8); on the goal: 0.
    np.testing.assert_allclose(v, [[2 * s, -2 * s], [1.2, 1.6], [0.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("value", "want"),
    [(3, 3), (np.int64(8), 8), (np.array([2]), 2), (4.0, 4), (np.float32(0.0), 0)],
)
def test_parse_action_accepts_ints(value, want):
    got = parse_action("learner_0", value, 9)
    assert got == want and type(got) is int


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (9, ValueError, r"must be in \[0, 9\): got 9"),
        (-1, ValueError, r"must be in \[0, 9\)"),
        (2.5, ValueError, "must be an int"),
        (float("nan"), ValueError, "must be an int"),
        (True, TypeError, "not a bool"),
        ("3", TypeError, "got str"),
        (None, TypeError, "got NoneType"),
        ([1, 2], ValueError, "one int"),
    ],
)
def test_parse_action_refuses(value, error, match):
    with pytest.raises(error, match=match):
        parse_action("learner_0", value, 9)


def test_parse_actions_dict():
    agents = ["learner_0", "learner_1", "learner_2"]
    got = parse_actions(
        {"learner_0": 1, "learner_2": 5, "learner_1": 0},
        ["learner_2", "learner_0"],
        agents,
        9,
    )
    assert got.tolist() == [5, 1]  # live order; learner_1 (not live) ignored
    with pytest.raises(ValueError, match="missing action for live agent 'learner_0'"):
        parse_actions({"learner_2": 1}, ["learner_0"], agents, 9)
    with pytest.raises(ValueError, match="unknown agent 'bob'"):
        parse_actions({"bob": 1}, [], agents, 9)
    with pytest.raises(TypeError, match="actions must be a dict"):
        parse_actions([1], [], agents, 9)


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (2**70, ValueError, r"must be in \[0, 9\): got 1180591620717411303424"),
        (1e300, ValueError, r"must be in \[0, 9\): got 1e\+300$"),
        (np.uint64(2**63), ValueError, r"must be in \[0, 9\)"),
        (np.bool_(True), TypeError, "not a bool"),
        (1 + 0j, TypeError, "got complex"),
        (b"1", TypeError, "got bytes"),
        ([[1], [1, 2]], TypeError, "must be an int"),
        (np.array([], dtype=int), ValueError, "one int"),
    ],
)
def test_parse_action_refuses_edge_values(value, error, match):
    with pytest.raises(error, match=match):
        parse_action("learner_0", value, 9)


def test_parse_action_label_names_the_caller_s_argument():
    with pytest.raises(ValueError, match=r"^actions\[2\] must be in \[0, 9\): got 9$"):
        parse_action("learner_0", 9, 9, label="actions[2]")


# -- action sets -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("action_set", "n"), [("sectors+goal", 9), ("sectors", 8), ("sectors+stay", 9)]
)
def test_action_set_sizes_the_env_action_space(action_set, n):
    import segswarm

    env = segswarm.parallel_env(action_set=action_set)
    assert action_count(8, action_set) == n == env.config.n_actions
    assert env.action_space("learner_0").n == n


def test_stay_action_stands_still_and_sectors_keep_their_directions():
    d = sector_directions(4)
    to_goal = np.array([[3.0, 4.0], [3.0, 4.0]])
    v = action_velocities(np.array([4, 2]), to_goal, d, 2.0, "sectors+stay")
    s = math.sqrt(0.5)
    np.testing.assert_allclose(v, [[0.0, 0.0], [2 * s, 2 * s]], atol=1e-12)


def test_without_the_goal_action_action_q_is_refused_and_q_minus_1_moves():
    import segswarm

    env = segswarm.parallel_env(n_groups=1, robots_per_group=2, action_set="sectors")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"in \[0, 8\)"):
        env.step({"learner_0": 8})
    before = env.positions[env.learner_robots[0]]
    env.step({"learner_0": 7})  # sector 7: centre at 157.5 degrees
    step = env.positions[env.learner_robots[0]] - before
    assert step[0] < 0 < step[1]


def test_unknown_action_set_is_an_error():
    import segswarm

    with pytest.raises(ValueError, match="action_set"):
        segswarm.parallel_env(action_set="goal-only")
