"""Goal-seeking ORCA (segswarm.policies.goal) on hand-built scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from segswarm.policies import make_policy
from segswarm.policies.base import SwarmView, orca_step
from segswarm.policies.goal import GoalOrcaConfig, GoalOrcaPolicy, own_group_cohesion
from segswarm.sim.neighbors import find_neighbors


def make_view(positions, groups, goals, velocities=None):
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0]
    return SwarmView(
        positions=pos,
        velocities=np.zeros((n, 2)) if velocities is None else np.asarray(velocities),
        groups=np.asarray(groups),
        goals=np.asarray(goals, dtype=np.float64),
        neighbors=find_neighbors(pos, 1.5, 10),
        controlled=np.ones(n, dtype=bool),
        speed=1.0,
        robot_radius=0.1,
        r1=0.5,
        r2=1.5,
        dt=0.1,
        rng=np.random.default_rng(0),
    )


def test_plain_goal_seeking_at_full_speed_then_arrival():
    # Robot 0 is 10 m from its goal: straight at it at 1 m/s. Robot 1 is 0.25 m
    # from its goal, inside the arrival radius r1 = 0.5: speed 0.25 / 0.5.
    view = make_view([[0.0, 0.0], [30.0, 0.25]], [0, 1], [[0.0, 10.0], [30.0, 0.0]])
    pref = GoalOrcaPolicy().preferred(view)
    np.testing.assert_allclose(pref, [[0.0, 1.0], [0.0, -0.5]], atol=1e-12)


def test_arrival_radius_overrides_r1():
    view = make_view([[0.0, 0.0]] * 1, [0], [[0.0, 0.5]])
    pref = GoalOrcaPolicy(GoalOrcaConfig(arrival_radius=2.0)).preferred(view)
    np.testing.assert_allclose(pref, [[0.0, 0.25]], atol=1e-12)  # 0.5 / 2.0


def test_own_group_cohesion_ignores_other_groups_and_far_robots():
    # Robot 0's own-group neighbours within r2: robots 1 (1, 0) and 2 (0, 1);
    # robot 3 is of the other group, robot 4 of its group but 5 m away.
    pos = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-0.5, 0.0], [5.0, 0.0]]
    view = make_view(pos, [0, 0, 0, 1, 0], [[0.0, 50.0], [0.0, -50.0]])
    c, cnt = own_group_cohesion(view)
    np.testing.assert_allclose(c[0], [0.5, 0.5], atol=1e-12)
    assert cnt[0] == 2 and cnt[4] == 0 and c[4].tolist() == [0.0, 0.0]


def test_cohesion_weight_adds_the_clipped_pull():
    # Goal straight up, own-group mean 1.0 m to the east: direction
    # (0, 1) + 0.5 * (1, 0), clipped to norm 1.
    pos = [[0.0, 0.0], [1.0, 0.0], [20.0, 20.0]]
    view = make_view(pos, [0, 0, 1], [[0.0, 50.0], [20.0, -50.0]])
    pref = GoalOrcaPolicy(GoalOrcaConfig(cohesion=0.5)).preferred(view)
    want = np.array([0.5, 1.0]) / math.hypot(0.5, 1.0)
    np.testing.assert_allclose(pref[0], want, atol=1e-12)


def test_avoid_is_orca_with_the_configured_margin_and_horizon():
    # Head-on at 1 m/s each, 1.2 m apart (neighbours within r2): they would
    # meet within tau = 2 s.
    pos = [[-0.6, 0.0], [0.6, 0.001]]
    vel = [[1.0, 0.0], [-1.0, 0.0]]
    view = make_view(pos, [0, 1], [[5.0, 0.0], [-5.0, 0.0]], velocities=vel)
    policy = GoalOrcaPolicy(GoalOrcaConfig(orca_tau=2.0, orca_margin=0.02))
    pref = policy.preferred(view)
    got = policy.avoid(view, pref)
    np.testing.assert_array_equal(got, orca_step(view, pref, 2.0, 0.02))
    # Both deflect sideways, in opposite directions, within the speed limit.
    assert got[0, 1] * got[1, 1] < 0 and abs(got[0, 1]) > 0.05
    assert np.all(np.linalg.norm(got, axis=1) <= 1.0 + 1e-12)


def test_is_registered_and_stateless():
    policy = make_policy("goal-orca")
    assert isinstance(policy, GoalOrcaPolicy) and policy.config == GoalOrcaConfig()
    view = make_view([[0.0, 0.0], [3.0, 0.0]], [0, 0], [[0.0, 10.0]])
    a = policy.preferred(view)
    policy.reset(2)
    policy.reset_rows(np.array([0]))
    np.testing.assert_array_equal(policy.preferred(view), a)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"cohesion": -1.0},
        {"orca_tau": 0.0},
        {"orca_margin": 2.0},
        {"arrival_radius": 0.0},
    ],
)
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        GoalOrcaConfig(**kwargs)


def test_config_rejects_unknown_keys_with_a_hint():
    with pytest.raises(TypeError, match="did you mean 'cohesion'"):
        GoalOrcaConfig.from_kwargs(cohesoin=1.0)
