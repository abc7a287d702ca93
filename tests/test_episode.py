"""The step core's stages, one at a time, on hand-built scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils import seeding

import segswarm
from segswarm.config import SegregationConfig
from segswarm.episode import INFO_KEYS, Episode
from segswarm.options import initial_scene
from segswarm.policies import make_policy
from segswarm.sim.outcomes import Outcome
from segswarm.sim.spawn import Scene


def make_episode(positions, groups, goals, learners, **fields):
    cfg = SegregationConfig(
        n_groups=len(goals),
        robots_per_group=len(groups) // len(goals),
        n_learners=len(learners),
        **fields,
    )
    ep = Episode(cfg, make_policy(cfg.scripted_policy, cfg.policy_config()))
    scene = Scene(
        positions=np.asarray(positions, dtype=float),
        groups=np.asarray(groups),
        goals=np.asarray(goals, dtype=float),
    )
    ep.start(scene, np.asarray(learners), np.random.default_rng(0))
    return ep


def pair_scene(**fields):
    """Robots 0 and 1 (group 0) 0.5 m apart, 2 and 3 (group 1) far away."""
    return make_episode(
        [[0.0, 0.0], [0.5, 0.0], [50.0, 50.0], [60.0, 50.0]],
        [0, 0, 1, 1],
        [[0.0, 3.0], [-50.0, 0.0]],
        [0],
        **fields,
    )


def test_start_copies_the_scene_and_senses():
    ep = pair_scene()
    assert ep.started and not ep.over and ep.step_count == 0
    assert ep.groups.tolist() == [0, 0, 1, 1] and ep.learner_robots.tolist() == [0]
    assert ep.controlled.tolist() == [False, True, True, True]
    assert ep.active.tolist() == [True] and ep.before is None
    s = ep.sensing
    # Learner 0 at the origin, goal (0, 3): distance 3; group 0's mean 3 and
    # sqrt(0.25 + 9); robot 1 is 0.5 m to the east: sigma_2 (0.5 is not < r1),
    # sector of angle 0 = floor(pi / (pi/4)) = 4, own group: +1.
    assert s.goal_distance.tolist() == [3.0]
    assert s.group_goal_distance[0] == pytest.approx((3 + math.sqrt(9.25)) / 2)
    counts = np.zeros(16)
    counts[8 + 4] = 1.0
    assert s.sensor.counts.tolist() == [counts.tolist()]
    assert s.sensor.has_mate.tolist() == [True]
    assert s.sensor.other_sectors.tolist() == [0]


def test_learner_velocities_sector_centres_and_goal():
    ep = pair_scene()
    # Action a heads along pi/8 + a pi/4 - pi; action 8 to the goal (0, 3).
    v = np.array(
        [ep.learner_velocities(np.array([0]), np.array([a]))[0] for a in (0, 4, 8)]
    )
    want = [
        [math.cos(-7 * math.pi / 8), math.sin(-7 * math.pi / 8)],
        [math.cos(math.pi / 8), math.sin(math.pi / 8)],
        [0.0, 1.0],
    ]
    np.testing.assert_allclose(v, want, atol=1e-12)


def test_command_uses_scripted_rows_and_learner_actions():
    ep = pair_scene()
    scripted = np.arange(10, 18, dtype=float).reshape(4, 2)
    vel = ep.command(scripted, np.array([0]), np.array([8]))
    np.testing.assert_allclose(vel, [[0, 1], [12, 13], [14, 15], [16, 17]], atol=1e-12)
    assert scripted[0].tolist() == [10.0, 11.0]  # the input is not modified
    # The learner's robot stands still when its learner does not act.
    none = np.array([], dtype=np.intp)
    vel = ep.command(scripted, none, none)
    assert vel[0].tolist() == [0.0, 0.0] and vel[1].tolist() == [12.0, 13.0]
    with pytest.raises(FloatingPointError):
        ep.command(np.full((4, 2), np.nan), np.array([0]), np.array([8]))


def test_advance_moves_senses_and_keeps_the_previous_sensing():
    ep = pair_scene()
    first = ep.sensing
    vel = np.zeros((4, 2))
    vel[0] = (0.0, 1.0)  # 0.1 m towards the goal in one step
    pairs = ep.advance(vel)
    assert pairs.shape == (0, 2) and ep.step_count == 1
    assert ep.before is first and ep.sensing is not first
    np.testing.assert_allclose(ep.positions[0], [0.0, 0.1], atol=1e-9)
    assert ep.sensing.goal_distance[0] == pytest.approx(2.9, abs=1e-9)


def test_contact_onsets_are_counted_once_per_contact():
    ep = pair_scene()
    towards = np.zeros((4, 2))
    towards[0], towards[1] = (1.0, 0.0), (-1.0, 0.0)
    ep.advance(towards)  # 0.5 -> 0.3 m apart: no contact
    assert ep.collisions_so_far == 0 and ep.last_contacts.shape == (0, 2)
    ep.advance(towards)  # would end 0.1 m apart: the discs (0.2 m) touch
    assert ep.collisions_so_far == 1 and ep.last_contacts.tolist() == [[0, 1]]
    ep.advance(towards)  # still pressed together: the same contact
    assert ep.collisions_so_far == 1 and ep.last_contacts.tolist() == [[0, 1]]
    for _ in range(5):  # driven apart until a step without contact
        ep.advance(-towards)
        if not ep.last_contacts.size:
            break
    assert ep.last_contacts.shape == (0, 2) and ep.collisions_so_far == 1
    for _ in range(5):  # and together again: a new contact
        ep.advance(towards)
        if ep.last_contacts.size:
            break
    assert ep.collisions_so_far == 2 and ep.last_contacts.tolist() == [[0, 1]]


def test_judge_needs_a_step_then_rewards_progress():
    ep = pair_scene(max_steps=10)
    with pytest.raises(RuntimeError, match="advance"):
        ep.judge(np.array([0]))
    vel = np.zeros((4, 2))
    vel[0] = (0.0, 1.0)
    ep.advance(vel)
    v = ep.judge(np.array([0]))
    # Running (a mate 0.5 m away, the group far from its goal); 0.1 m closer:
    # +r / max_steps.
    assert v.outcomes.tolist() == [Outcome.RUNNING] and v.rewards.tolist() == [0.1]
    assert not v.terminated[0] and not v.truncated[0] and not v.timed_out
    ep.advance(-vel)
    assert ep.judge(np.array([0])).rewards.tolist() == [-0.1]


def test_judge_truncates_at_max_steps_and_finish_ends_the_episode():
    ep = pair_scene(max_steps=2)
    ep.advance(np.zeros((4, 2)))
    v = ep.judge(np.array([0]))
    assert not v.timed_out and v.outcomes.tolist() == [Outcome.RUNNING]
    ep.finish(v)
    assert not ep.over and ep.active.tolist() == [True]
    ep.advance(np.zeros((4, 2)))
    v = ep.judge(np.array([0]))
    assert v.timed_out and v.truncated.tolist() == [True]
    assert v.outcomes.tolist() == [Outcome.TIMEOUT]
    ep.finish(v)
    assert ep.over and ep.controlled.all() and not ep.active.any()


def test_finish_hands_a_finished_learner_to_the_scripted_policy():
    # Two learners; learner 0 alone (lost at once), learner 1 with its mate.
    ep = make_episode(
        [[0.0, 0.0], [50.0, 0.0], [20.0, 0.0], [20.5, 0.0]],
        [0, 0, 1, 1],
        [[0.0, 30.0], [20.0, 30.0]],
        [0, 2],
    )
    ep.advance(ep.command(np.zeros((4, 2)), np.array([0, 1]), np.array([8, 8])))
    v = ep.judge(np.array([0, 1]))
    assert v.outcomes.tolist() == [Outcome.LOST, Outcome.RUNNING]
    ep.finish(v)
    assert ep.active.tolist() == [False, True] and not ep.over
    assert ep.controlled.tolist() == [True, True, False, True]


def test_observe_and_infos():
    ep = pair_scene(observation="paper+goal")
    obs = ep.observe(np.array([0]))
    assert obs.dtype == np.float32 and obs.shape == (1, 19)
    assert obs[0, 12] == 1.0 and obs[0, 16:].tolist() == [0.0, 1.0, 3.0]
    (info,) = ep.learner_infos(np.array([0]), np.array([0]))
    assert tuple(info) == INFO_KEYS
    assert info["robot_index"] == 0 and info["distance_to_goal"] == 3.0
    assert info["swarm_segregated"] == 1 and info["collisions_so_far"] == 0
    assert ep.learner_infos(np.array([], dtype=np.intp), np.array([])) == []


def test_step_runs_the_stages_like_the_env():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=2)
    env.reset(seed=1)
    ep = env.episode
    twin = Episode(env.config, make_policy("fl-orca"))
    rng, _ = seeding.np_random(1)
    scene, learners = initial_scene(env.config, rng)
    # The env's own generator, seeded with 1 the same way, drew the same scene.
    twin.start(scene, learners, rng)
    np.testing.assert_array_equal(twin.positions, ep.positions)
    for _ in range(10):  # this seed's learners both run for 10 steps
        out = env.step({"learner_0": 8, "learner_1": 3})
        t = twin.step(twin.scripted_velocities(), np.array([0, 1]), np.array([8, 3]))
        np.testing.assert_array_equal(twin.positions, ep.positions)
        assert t.verdict.rewards.tolist() == [out[1]["learner_0"], out[1]["learner_1"]]
        assert t.infos == [out[4]["learner_0"], out[4]["learner_1"]]


def test_initial_scene_rolls_the_generator_back_on_a_bad_option():
    cfg = SegregationConfig()
    rng = np.random.default_rng(1)
    before = rng.bit_generator.state
    with pytest.raises(ValueError, match="positions"):
        initial_scene(cfg, rng, {"positions": np.zeros((3, 2))})
    assert rng.bit_generator.state == before
    with pytest.raises(TypeError, match="options must be a dict"):
        initial_scene(cfg, rng, [("positions", 1)])  # type: ignore[arg-type]


def test_stages_refuse_before_start_and_after_the_end():
    cfg = SegregationConfig()
    ep = Episode(cfg, make_policy(cfg.scripted_policy))
    assert not ep.started and ep.over
    with pytest.raises(RuntimeError, match="reset"):
        ep.sense()
    ep = pair_scene(max_steps=1)
    ep.step(np.zeros((4, 2)), np.array([0]), np.array([8]))
    with pytest.raises(RuntimeError, match="over"):
        ep.step(np.zeros((4, 2)), np.array([0]), np.array([8]))
