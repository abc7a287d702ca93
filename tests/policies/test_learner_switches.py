"""The switches of how scripted robots treat learners, on hand-built scenes.

``learner_avoidance``, ``learner_in_group`` and ``learner_in_others`` reach the
policies as per-robot arrays of the SwarmView (``learner_terms``); each test
builds a scene whose answer is worked out by hand and checks that the switch
moves the scripted robots the documented way.
"""

from __future__ import annotations

import numpy as np
import pytest

import segswarm
from segswarm.policies import make_policy
from segswarm.policies.base import (
    SwarmView,
    flock_neighbors,
    learner_terms,
    orca_responsibility,
    orca_step,
)
from segswarm.policies.florca import FLOrcaConfig, FLOrcaPolicy
from segswarm.policies.goal import GoalOrcaConfig, GoalOrcaPolicy
from segswarm.sim.neighbors import find_neighbors
from segswarm.vector import SegregationVectorEnv


def view(positions, groups, goals, controlled, velocities=None, **switches):
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0]
    ctrl = np.asarray(controlled, dtype=bool)
    return SwarmView(
        positions=pos,
        velocities=np.zeros((n, 2)) if velocities is None else np.asarray(velocities),
        groups=np.asarray(groups, dtype=np.intp),
        goals=np.asarray(goals, dtype=np.float64),
        neighbors=find_neighbors(pos, 1.5, 10),
        controlled=ctrl,
        speed=1.0,
        robot_radius=0.1,
        r1=0.5,
        r2=1.5,
        dt=0.1,
        rng=np.random.default_rng(0),
        **learner_terms(ctrl, **switches),
    )


def test_defaults_add_nothing_to_the_view():
    # Today's behaviour is the view without the arrays, bit for bit.
    ctrl = np.array([True, False, True])
    assert learner_terms(ctrl) == {}
    assert set(learner_terms(ctrl, "none", "none", "none")) == {
        "avoidance",
        "flock_mate",
        "flock_rival",
    }
    assert set(learner_terms(ctrl, in_group="full")) == {"group_member"}


# -- learner_avoidance ------------------------------------------------------------

# Scripted robot 0 moves at 0.5 m/s along +x straight at a standing learner
# (robot 1) 1 m ahead, a hair above its path: a collision within ORCA's 3 s.
HEAD_ON = dict(
    positions=[[0.0, 0.0], [1.0, 0.05]],
    groups=[0, 0],
    goals=[[10.0, 0.0]],
    controlled=[True, False],
    velocities=[[0.5, 0.0], [0.0, 0.0]],
)
PREF = np.array([[0.5, 0.0], [0.0, 0.0]])


def deviation(avoidance: str) -> np.ndarray:
    v = view(**HEAD_ON, avoidance=avoidance)
    return orca_step(v, PREF, tau=3.0, margin=0.05)[0] - PREF[0]


def test_no_avoidance_drives_straight_at_the_learner():
    assert np.array_equal(deviation("none"), [0.0, 0.0])


def test_full_avoidance_deviates_and_reciprocal_takes_half_of_it():
    # One half-plane, preferred = current velocity: ORCA moves the velocity by
    # exactly responsibility * u (the projection onto the half-plane's line).
    full, half = deviation("full"), deviation("reciprocal")
    assert np.linalg.norm(full) > 0.05
    assert full[1] < 0.0  # the learner is a hair above the path: pass below it
    np.testing.assert_allclose(half, 0.5 * full, atol=1e-9)


@pytest.mark.parametrize(
    ("avoidance", "scripted_share", "seat_share"),
    [("full", 1.0, 0.5), ("reciprocal", 0.5, 0.5), ("none", 0.0, 1.0)],
)
def test_responsibility_of_scripted_robots_and_of_a_seat(
    avoidance, scripted_share, seat_share
):
    # A seat driven by the scripted policy (the ceiling) takes what the
    # scripted robots leave it, at least half.
    resp = orca_responsibility(view(**HEAD_ON, avoidance=avoidance))
    assert resp[0, 0] == scripted_share and resp[1, 0] == seat_share


@pytest.mark.parametrize("policy", ["goal-orca", "fl-orca"])
def test_in_the_env_no_avoidance_runs_into_a_standing_learner(policy):
    # One group: a scripted robot 1.2 m behind the learner, the goal beyond it
    # on the robot's line, the learner a hair off it; the learner stands still
    # (action q of "sectors+stay"). Drift is the robot's largest |y| before the
    # step that ends the learner's episode.
    def run(avoidance: str) -> tuple[float, int]:
        env = segswarm.parallel_env(
            n_groups=1,
            robots_per_group=2,
            scripted_policy=policy,
            action_set="sectors+stay",
            learner_avoidance=avoidance,
        )
        env.reset(
            seed=0,
            options={
                "positions": [[-1.2, 0.0], [0.0, 0.05]],
                "groups": [0, 0],
                "goals": [[4.0, 0.0]],
                "learner_robots": [1],
            },
        )
        drift, outcome = 0.0, 0
        for _ in range(20):
            if not env.agents:
                break
            _, _, _, _, info = env.step({"learner_0": 8})
            outcome = info["learner_0"]["outcome"]
            if outcome == segswarm.Outcome.RUNNING:
                drift = max(drift, abs(float(env.positions[0, 1])))
        return drift, outcome

    drift, outcome = run("none")
    assert drift == 0.0 and outcome == segswarm.Outcome.COLLISION
    for avoidance in ("full", "reciprocal"):
        drift, outcome = run(avoidance)
        assert drift > 0.05 and outcome != segswarm.Outcome.COLLISION


# -- learner_in_others ---------------------------------------------------------------

# Scripted robot 0 (group 1) heads along +x; the learner (group 0) is ahead to
# its left, within every radius of both variants' rules.
BESIDE = dict(
    positions=[[0.0, 0.0], [0.3, 0.2]],
    groups=[1, 0],
    goals=[[-10.0, 0.0], [10.0, 0.0]],
    controlled=[True, False],
)


@pytest.mark.parametrize("variant", ["segswarm", "paper"])
def test_other_groups_make_way_for_a_member_and_ignore_a_stranger(variant):
    def pref(in_others: str) -> np.ndarray:
        policy = FLOrcaPolicy(FLOrcaConfig(variant=variant))
        policy.reset(2)
        return policy.preferred(view(**BESIDE, in_others=in_others))[0]

    member, stranger = pref("member"), pref("none")
    # Ignored, the learner leaves robot 0 alone with its goal: straight on.
    np.testing.assert_allclose(stranger, [1.0, 0.0], atol=1e-12)
    # As a member of group 0, it pushes robot 0 away (the learner is at +y).
    assert member[1] < -0.05


def test_a_stranger_raises_no_conflict_flag():
    flags = {}
    for in_others in ("member", "none"):
        policy = FLOrcaPolicy()
        policy.reset(2)
        policy.preferred(view(**BESIDE, in_others=in_others))
        flags[in_others] = bool(policy.conflict[0])
    assert flags == {"member": True, "none": False}


# -- learner_in_group ----------------------------------------------------------------

# Scripted robots 0 and 1 of group 0 and the learner (2), all within r2 of 0.
TRIO = dict(
    positions=[[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
    groups=[0, 0, 0],
    goals=[[10.0, 0.0]],
    controlled=[True, True, False],
)


def test_mates_cohere_towards_the_learner_unless_it_is_left_out():
    policy = GoalOrcaPolicy(GoalOrcaConfig(cohesion=1.0))
    # ĝ = (1, 0). Counted: c = mean((0, 1), (1, 0)) = (0.5, 0.5), direction
    # (1.5, 0.5). Left out: c = (0, 1), direction (1, 1). Both clipped to 1.
    local = policy.preferred(view(**TRIO, in_group="local"))[0]
    none = policy.preferred(view(**TRIO, in_group="none"))[0]
    np.testing.assert_allclose(local, np.array([1.5, 0.5]) / np.sqrt(2.5), atol=1e-12)
    np.testing.assert_allclose(none, np.array([1.0, 1.0]) / np.sqrt(2.0), atol=1e-12)


def test_flock_neighbors_drops_only_the_left_out_learner():
    v = view(**TRIO, in_group="none")
    assert 2 not in flock_neighbors(v)[0] and 1 in flock_neighbors(v)[0]
    assert 2 in v.neighbors.knn[0]  # still a neighbour for ORCA and the sensor
    w = view(**TRIO, in_others="none")  # one group: nothing to drop
    assert np.array_equal(flock_neighbors(w), w.neighbors.knn)


def test_full_membership_puts_the_learner_into_the_group_centroid():
    # Scripted robots on x = 0, the goal on x = 0, the learner 3 m off to the
    # side (no one's neighbour): counted in the centroid only under "full".
    scene = dict(
        positions=[[0.0, 0.0], [0.0, 1.0], [3.0, 0.0]],
        groups=[0, 0, 0],
        goals=[[0.0, -10.0]],
        controlled=[True, True, False],
    )

    def pref(in_group: str) -> np.ndarray:
        policy = FLOrcaPolicy()
        policy.reset(3)
        return policy.preferred(view(**scene, in_group=in_group))[0]

    assert pref("local")[0] == 0.0 and pref("none")[0] == 0.0
    assert pref("full")[0] > 0.05  # pulled towards the learner, waited for


# -- plumbing: config -> episode -> view, and the vector env -------------------------


def test_episode_view_follows_the_learner_and_its_handover():
    env = segswarm.parallel_env(
        n_groups=2,
        robots_per_group=3,
        learner_in_group="none",
        learner_in_others="none",
        learner_avoidance="reciprocal",
        max_steps=50,
    )
    env.reset(seed=1)
    robot = int(env.learner_robots[0])
    v = env.episode.policy_view()
    assert not v.flock_mate[robot] and not v.flock_rival[robot]
    assert v.avoidance[robot] == 0.5 and v.flock_mate.sum() == 5
    while env.agents:
        env.step({"learner_0": 8})
    if not env.episode_over:
        # The finished learner's robot is an ordinary scripted robot again.
        w = env.episode.policy_view()
        assert w.flock_mate[robot] and w.flock_rival[robot]


def test_vector_env_batches_the_switches_like_lone_envs():
    kw = dict(
        n_groups=2,
        robots_per_group=4,
        max_steps=40,
        learner_avoidance="none",
        learner_in_group="full",
        learner_in_others="none",
    )
    venv = SegregationVectorEnv(3, **kw)
    solo = [segswarm.parallel_env(**kw) for _ in range(3)]
    venv.reset(seed=5)
    for i, e in enumerate(solo):
        e.reset(seed=5 + i)
    rng = np.random.default_rng(1)
    for _ in range(60):
        acts = rng.integers(0, 9, size=3)
        venv.step(acts)
        for i, e in enumerate(solo):
            e.step({"learner_0": int(acts[i])})
            if not e.agents:
                e.reset()
            assert np.array_equal(venv.envs[i].positions, e.positions)


def test_switch_values_are_validated():
    with pytest.raises(ValueError, match="learner_avoidance"):
        segswarm.parallel_env(learner_avoidance="half")
    with pytest.raises(ValueError, match="learner_in_group"):
        segswarm.parallel_env(learner_in_group="all")
    with pytest.raises(ValueError, match="learner_in_others"):
        segswarm.parallel_env(learner_in_others="ignored")


def test_policies_from_the_registry_take_the_switches():
    # Every registered policy reads the view's arrays (no policy ignores them):
    # with the learner ignored by everyone, no scripted row depends on it.
    for name in ("fl-orca", "goal-orca", "potential", "fl-orca-paper"):
        base = dict(TRIO, controlled=[True, True, False])
        far = dict(base, positions=[[0.0, 0.0], [0.0, 1.0], [0.6, 0.1]])
        out = []
        for scene in (base, far):
            policy = make_policy(name)
            policy.reset(3)
            v = view(**scene, avoidance="none", in_group="none", in_others="none")
            out.append(policy.avoid(v, policy.preferred(v))[:2])
        np.testing.assert_allclose(out[0], out[1], atol=1e-12, err_msg=name)
