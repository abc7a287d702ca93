"""Tests for FL-ORCA (segswarm.policies.florca): paper rules and segswarm rules."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from segswarm.env import SegregationEnv
from segswarm.policies.base import SwarmView
from segswarm.policies.florca import FLOrcaConfig, FLOrcaPolicy
from segswarm.report import run_episode
from segswarm.sim.neighbors import find_neighbors

R1, R2 = 0.5, 1.5


def make_view(
    positions,
    groups,
    goals,
    velocities=None,
    speed: float = 1.0,
    seed: int = 0,
) -> SwarmView:
    """A SwarmView of a hand-built scene, neighbours from the real search."""
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0]
    vel = np.zeros((n, 2)) if velocities is None else np.asarray(velocities, float)
    return SwarmView(
        positions=pos,
        velocities=vel,
        groups=np.asarray(groups, dtype=np.intp),
        goals=np.asarray(goals, dtype=np.float64),
        neighbors=find_neighbors(pos, R2, 10),
        controlled=np.ones(n, dtype=bool),
        speed=speed,
        robot_radius=0.1,
        r1=R1,
        r2=R2,
        dt=0.1,
        rng=np.random.default_rng(seed),
    )


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def paper_policy(n: int) -> FLOrcaPolicy:
    policy = FLOrcaPolicy(FLOrcaConfig(variant="paper"))
    policy.reset(n)
    return policy


def segswarm_policy(n: int, **kwargs) -> FLOrcaPolicy:
    policy = FLOrcaPolicy(FLOrcaConfig(variant="segswarm", **kwargs))
    policy.reset(n)
    return policy


# --------------------------------------------------------------------------
# config
# --------------------------------------------------------------------------


def test_default_variant_is_segswarm():
    assert FLOrcaConfig().variant == "segswarm"


@pytest.mark.parametrize(
    ("kwargs", "margin"),
    [
        ({"variant": "paper"}, 0.05),
        ({"variant": "segswarm"}, 0.1),
        ({"variant": "paper", "orca_margin": 0.02}, 0.02),
    ],
)
def test_orca_margin_defaults_per_variant(kwargs, margin):
    assert FLOrcaConfig(**kwargs).margin == margin


@pytest.mark.parametrize(
    "kwargs",
    [
        {"variant": "kumar"},
        {"orca_margin": -0.01},
        {"veer_angle": -1.0},
        {"veer_full": 0.0},
        {"conflict_speed": 1.5},
        {"repulsion_radius": 0.0},
        {"group_cohesion": -0.1},
        {"same_way_angle": 181.0},
        {"detour_slack": -0.1},
    ],
)
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        FLOrcaConfig(**kwargs)


# --------------------------------------------------------------------------
# paper variant: its rules (segswarm/policies/florca.py) on hand-built neighbourhoods
# --------------------------------------------------------------------------


def test_paper_other_ahead_free_view():
    """15c + 0.5s + 5a + 0.35ĝ, clipped to norm 1, scaled to w."""
    # Robot 0 heads +x. Mate beside it (not in the 20° view cone); an other-group
    # robot at 39.8° and 0.39 m: ahead within 45° (separation) and 90° (other
    # ahead), outside the view cone, so the view is free.
    pos = [[0.0, 0.0], [0.0, 0.6], [0.3, -0.25]]
    vel = [[0.0, 0.0], [0.5, 0.0], [0.0, 0.0]]
    goals = [[10.0, 0.0], [-10.0, 0.0]]
    view = make_view(pos, [0, 0, 1], goals, vel, speed=0.8, seed=3)
    u = np.random.default_rng(3).uniform(size=3)[0]
    policy = paper_policy(3)
    out = policy.preferred(view)
    c = np.array([0.0, 0.6])
    a = np.array([0.5, 0.0])
    s = -np.array([0.3, -0.25]) / 2 * (1 + 0.2 * u)
    g = np.array([1.0, 0.0])
    expected = 0.8 * unit(15 * c + 0.5 * s + 5 * a + 0.35 * g)
    np.testing.assert_allclose(out[0], expected, atol=1e-12)
    assert policy.free_view[0]
    assert not policy.follower[0]


def test_paper_clear_otherwise_is_clipped_and_scaled():
    """ĝ + c + a; a sum longer than 1 is clipped to 1, then scaled to w."""
    pos = [[0.0, 0.0], [-0.4, 0.3]]
    vel = [[0.0, 0.0], [0.2, 0.4]]
    view = make_view(pos, [0, 0], [[0.0, 10.0]], vel, speed=0.5)
    out = paper_policy(2).preferred(view)
    g, c, a = np.array([0.0, 1.0]), np.array([-0.4, 0.3]), np.array([0.2, 0.4])
    expected = 0.5 * unit(g + c + a)
    np.testing.assert_allclose(out[0], expected, atol=1e-12)
    assert np.linalg.norm(out[0]) == pytest.approx(0.5)


def test_paper_clear_turn_right():
    """No free view, no leader, another group near: ĝ + 15c + 2a + 50ĝ⊥ (right)."""
    # The other-group robot is 1.005 m ahead: blocks the view (< r2) but is
    # farther than d_ahead = 0.8, so "other ahead" is false.
    pos = [[0.0, 0.0], [1.0, 0.1]]
    view = make_view(pos, [0, 1], [[10.0, 0.0], [-10.0, 0.0]])
    policy = paper_policy(2)
    out = policy.preferred(view)
    np.testing.assert_allclose(out[0], unit([1.0, -50.0]), atol=1e-12)
    assert not policy.free_view[0]
    assert out[0, 1] < 0  # heading +x, right is -y


def test_paper_follower_flag_reads_last_step():
    """A robot follows a mate only if that mate had free view at the last step."""
    # Robot 1 is ahead of robot 0 within the view cone; nothing is ahead of 1.
    pos = [[0.0, 0.0], [0.45, 0.1]]
    view = make_view(pos, [0, 0], [[10.0, 0.0]])
    policy = paper_policy(2)
    first = policy.preferred(view)
    # After reset nobody had free view: robot 0 cannot follow yet.
    assert not policy.follower[0]
    assert policy.free_view[1]
    np.testing.assert_allclose(first[0], unit([1.45, 0.1]), atol=1e-12)
    second = policy.preferred(view)
    assert policy.follower[0]
    lead = np.array([0.45, 0.1])
    expected = unit(np.array([1.0, 0.0]) + 10 * lead + 50 * lead)
    np.testing.assert_allclose(second[0], expected, atol=1e-12)


def test_paper_arrival_slows_inside_r1():
    pos = [[0.0, 0.0], [-1.0, 0.0]]
    view = make_view(pos, [0, 0], [[0.25, 0.0]])
    out = paper_policy(2).preferred(view)
    np.testing.assert_allclose(out[0], [0.25 / R1, 0.0], atol=1e-12)


# --------------------------------------------------------------------------
# segswarm variant: each rule in a small scene
# --------------------------------------------------------------------------


def test_segswarm_group_cohesion_uses_the_centroid():
    """Mates out of sensing range are still pulled together (group centroid)."""
    pos = [[0.0, 1.0], [0.0, -1.0]]  # 2 m apart: not neighbours
    view = make_view(pos, [0, 0], [[10.0, 0.0]])
    out = segswarm_policy(2, cohesion_slack=0.0).preferred(view)
    np.testing.assert_allclose(out[0], unit([1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(out[1], unit([1.0, 1.0]), atol=1e-12)


def test_segswarm_cohesion_slack_scales_with_group_size():
    """No pull within cohesion_slack * sqrt(N) of the centroid, linear beyond."""
    # 4 robots on a cross, 1 m from the centroid: slack 0.15 * 2 = 0.3 m.
    pos = [[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0], [1.0, 0.0]]
    view = make_view(pos, [0] * 4, [[0.0, 50.0]])
    out = segswarm_policy(4, alignment=0.0).preferred(view)
    # Robot 0 is ahead of the centroid: heading (0, 1), pull (0, -0.7).
    np.testing.assert_allclose(out[0], [0.0, 0.3], atol=1e-12)
    wide = segswarm_policy(4, alignment=0.0, cohesion_slack=0.5).preferred(view)
    np.testing.assert_allclose(wide[0], [0.0, 1.0], atol=1e-12)


def test_segswarm_group_ignores_learners():
    """A learner (not controlled) neither moves the centroid nor votes to veer."""
    pos = [[0.0, 1.0], [0.0, -1.0], [0.0, -9.0], [1.0, -9.0]]
    vel = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-1.0, 0.0]]
    view = make_view(pos, [0, 0, 0, 1], [[10.0, 0.0], [-10.0, 0.0]], vel)
    view = dataclasses.replace(view, controlled=np.array([True, True, False, True]))
    policy = segswarm_policy(4, cohesion_slack=0.0)
    first = policy.preferred(view)
    np.testing.assert_allclose(first[0], unit([1.0, -1.0]), atol=1e-12)
    # The learner (robot 2) faces robot 3 head-on: flagged, but its group of
    # scripted robots 0 and 1 does not turn.
    assert policy.conflict[2]
    second = policy.preferred(view)
    np.testing.assert_allclose(second[:2], first[:2], atol=1e-12)


def test_segswarm_cohesion_cap_pulls_stragglers_harder():
    pos = [[0.0, 3.0], [0.0, -3.0]]
    view = make_view(pos, [0, 0], [[10.0, 0.0]])
    out = segswarm_policy(2, cohesion_max=2.0).preferred(view)
    np.testing.assert_allclose(out[0], unit([1.0, -2.0]), atol=1e-12)


def test_segswarm_repulsion_and_group_repulsion():
    """Another group 1.2 m ahead: q = -(1 - 1.2/1.5) ê, weighted 2 + 1 (group)."""
    pos = [[0.0, 0.0], [1.2, 0.0]]
    vel = [[0.0, 0.0], [0.0, 0.0]]
    goals = [[10.0, 0.0], [-10.0, 0.0]]
    view = make_view(pos, [0, 1], goals, vel)
    out = segswarm_policy(2).preferred(view)
    fall = 1 - 1.2 / 1.5
    np.testing.assert_allclose(out[0], [1 - 3 * fall, 0.0], atol=1e-12)
    np.testing.assert_allclose(out[1], [-(1 - 3 * fall), 0.0], atol=1e-12)


def test_segswarm_right_hand_rule_one_step_later():
    """Head-on groups: no veer at the first step, both turn right at the next."""
    pos = [[0.0, 0.0], [1.2, 0.0]]
    vel = [[1.0, 0.0], [-1.0, 0.0]]
    goals = [[10.0, 0.0], [-10.0, 0.0]]
    view = make_view(pos, [0, 1], goals, vel)
    policy = segswarm_policy(2, alignment=0.0)
    first = policy.preferred(view)
    assert first[0, 1] == pytest.approx(0.0)
    assert policy.conflict.all()
    second = policy.preferred(view)
    fall = 1 - 1.2 / 1.5
    h = math.radians(45.0)
    expected = np.array([math.cos(h) - 3 * fall, -math.sin(h)])
    assert np.linalg.norm(expected) < 1  # not clipped: the push slows it down
    np.testing.assert_allclose(second[0], expected, atol=1e-12)
    # Point symmetric: each passes the other on its own right.
    np.testing.assert_allclose(second[1], -second[0], atol=1e-12)
    assert second[0, 1] < 0 < second[1, 1]


def test_segswarm_no_conflict_with_fellow_travellers():
    """Another group ahead moving our way does not make us veer."""
    pos = [[0.0, 0.0], [1.2, 0.0]]
    vel = [[1.0, 0.0], [1.0, 0.0]]
    goals = [[10.0, 0.0], [10.0, 5.0]]
    view = make_view(pos, [0, 1], goals, vel)
    policy = segswarm_policy(2, alignment=0.0, repulsion=0.0, group_repulsion=0.0)
    policy.preferred(view)
    assert not policy.conflict[0]
    second = policy.preferred(view)
    np.testing.assert_allclose(second[0], [1.0, 0.0], atol=1e-12)


def test_segswarm_partial_veer_below_veer_full():
    """A group turns by veer_angle * (flagged fraction / veer_full)."""
    # Group 0: robot 0 faces an oncoming robot of group 1, robots 2-4 are far.
    pos = [[0.0, 0.0], [1.2, 0.0], [-5.0, 0.0], [-5.0, 0.5], [-5.0, -0.5]]
    vel = [[0.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    goals = [[100.0, 0.0], [-100.0, 0.0]]
    view = make_view(pos, [0, 1, 0, 0, 0], goals, vel)
    kwargs = {
        "group_cohesion": 0.0,
        "alignment": 0.0,
        "repulsion": 0.0,
        "group_repulsion": 0.0,
        "veer_full": 0.5,
        "veer_angle": 40.0,
    }
    policy = segswarm_policy(5, **kwargs)
    policy.preferred(view)
    second = policy.preferred(view)
    # 1 of 4 flagged = 0.25 = half of veer_full: a 20° turn of the group heading.
    centroid = np.mean(np.asarray(pos)[[0, 2, 3, 4]], axis=0)
    h = unit(np.asarray(goals[0]) - centroid)
    phi = -math.radians(20.0)
    turned = [
        math.cos(phi) * h[0] - math.sin(phi) * h[1],
        math.sin(phi) * h[0] + math.cos(phi) * h[1],
    ]
    for i in (0, 2, 3, 4):
        np.testing.assert_allclose(second[i], turned, atol=1e-12)


# --------------------------------------------------------------------------
# end to end
# --------------------------------------------------------------------------


def swarm(n_groups: int, robots: int, **policy) -> SegregationEnv:
    return SegregationEnv(
        n_groups=n_groups,
        robots_per_group=robots,
        n_learners=0,
        max_steps=400,
        policy_params=policy,
    )


@pytest.mark.parametrize("variant", ["segswarm", "paper"])
def test_same_seed_same_trajectory(variant):
    runs = []
    for _ in range(2):
        env = swarm(3, 5, variant=variant)
        env.reset(seed=7)
        for _ in range(40):
            env.step({})
        runs.append(env.positions.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_two_groups_cross_segregated_without_contact():
    env = swarm(2, 5)
    for seed in range(2):
        ep = run_episode(env, seed)
        assert ep["all_arrived"]
        assert ep["contacts"] == 0
        assert ep["mixing"] < 0.05
        assert ep["pairwise_segregation"] > 0.95
        assert ep["integrity"] > 0.99


def test_four_groups_mix_less_than_paper_rules():
    seg = run_episode(swarm(4, 10), 0)
    paper = run_episode(swarm(4, 10, variant="paper"), 0)
    assert seg["all_arrived"]
    assert seg["contacts"] == 0
    assert seg["mixing"] < 0.10 < paper["mixing"]


# --------------------------------------------------------------------------
# state rows (one of several batched worlds restarting)
# --------------------------------------------------------------------------


def test_reset_rows_clears_only_the_given_robots():
    # Two robots alone on their way (nobody ahead): both get free_view, and
    # the segswarm variant's conflict flag is raised by the head-on pair.
    view = make_view([[0.0, 0.0], [0.0, 5.0]], [0, 0], [[0.0, 50.0]])
    paper = paper_policy(2)
    paper.preferred(view)
    assert paper.free_view.tolist() == [True, True]
    paper.reset_rows(np.array([1]))
    assert paper.free_view.tolist() == [True, False]
    assert paper.follower.tolist() == [False, False]
    head_on = make_view([[0.0, 0.0], [0.0, 1.0]], [0, 1], [[0.0, 50.0], [0.0, -50.0]])
    seg = segswarm_policy(2)
    seg.preferred(head_on)
    assert seg.conflict.tolist() == [True, True]
    seg.reset_rows(np.array([0]))
    assert seg.conflict.tolist() == [False, True]
