"""Each termination, its outcome code and reward, and the shaping reward's sign."""

from __future__ import annotations

import math

import numpy as np
import pytest

import segswarm
from segswarm.env import CAPTURED, COLLISION, LOST, SUCCESS, TIMEOUT
from segswarm.sim.metrics import group_goal_distance
from segswarm.sim.outcomes import Outcome, judge_robots
from segswarm.sim.sensing import learner_sensor

Q = 8
GOAL_ACTION = Q


def sector_towards(deg):
    """The action whose sector centre is closest to direction `deg`."""
    centres = np.degrees(math.pi / Q + np.arange(Q) * 2 * math.pi / Q - math.pi)
    diff = (centres - deg + 180) % 360 - 180
    return int(np.argmin(np.abs(diff)))


def make(n_learners=1, max_steps=100, m=2, r=5, **kw):
    return segswarm.parallel_env(
        n_groups=m, robots_per_group=r, n_learners=n_learners, max_steps=max_steps, **kw
    )


def far(n):
    return np.stack([60.0 + 5.0 * np.arange(n), np.full(n, -60.0)], axis=1)


def test_collision_between_two_learners_head_on():
    env = make(n_learners=2)
    pos = far(10)
    d = np.array([math.cos(math.pi / 8), math.sin(math.pi / 8)])  # centre of sector 4
    pos[0], pos[5] = (0.0, 0.0), 0.35 * d
    pos[1] = (-0.6, 0.0)  # a mate for robot 0, so 0 is not lost
    pos[6] = 0.35 * d + np.array([0.6, 0.0])  # a mate for robot 5
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0, 5]})
    # Closing at 2 m/s for 0.1 s: centres end 0.15 m apart < 2 * radius.
    _, rew, term, trunc, info = env.step({"learner_0": 4, "learner_1": 0})
    for a in ("learner_0", "learner_1"):
        assert info[a]["outcome"] == COLLISION
        assert term[a] and not trunc[a]
        assert rew[a] == -1.0
    assert env.agents == []
    assert info["learner_0"]["collisions_so_far"] >= 1


def test_collision_beats_lost():
    # Two learners of different groups, nobody else near: both lost and colliding.
    env = make(n_learners=2)
    pos = far(10)
    d = np.array([math.cos(math.pi / 8), math.sin(math.pi / 8)])
    pos[0], pos[5] = (0.0, 0.0), 0.35 * d
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0, 5]})
    _, _, _, _, info = env.step({"learner_0": 4, "learner_1": 0})
    assert info["learner_0"]["outcome"] == COLLISION == info["learner_1"]["outcome"]


def test_lost():
    env = make()
    pos = far(10)
    pos[0] = (0.0, 0.0)
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0]})
    _, rew, term, _, info = env.step({"learner_0": 0})
    assert info["learner_0"]["outcome"] == LOST
    assert term["learner_0"] and rew["learner_0"] == -1.0


def test_captured():
    # Lost (no mate within r2) with other-group robots in 4 of the 8 sectors.
    env = make()
    pos = far(10)
    pos[0] = (0.0, 0.0)
    for k, i in enumerate(range(5, 9)):
        a = math.radians(22.5 + 90 * k)
        pos[i] = (math.cos(a), math.sin(a))
    goals = np.array([[60.0, 60.0], pos[5:10].mean(0)])
    env.reset(seed=0, options={"positions": pos, "goals": goals, "learner_robots": [0]})
    _, rew, term, _, info = env.step({"learner_0": GOAL_ACTION})
    assert info["learner_0"]["outcome"] == CAPTURED
    assert term["learner_0"] and rew["learner_0"] == -1.0


def test_three_other_sectors_is_lost_not_captured():
    env = make()
    pos = far(10)
    pos[0] = (0.0, 0.0)
    for k, i in enumerate(range(5, 8)):
        a = math.radians(22.5 + 90 * k)
        pos[i] = (math.cos(a), math.sin(a))
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0]})
    _, _, _, _, info = env.step({"learner_0": GOAL_ACTION})
    assert info["learner_0"]["outcome"] == LOST


def cluster(centre, count, pitch=0.4):
    return np.array([[centre[0] + pitch * k, centre[1]] for k in range(count)])


def test_success_when_group_mean_distance_below_r2():
    env = make()
    pos = far(10)
    pos[0:5] = cluster((0.0, 0.0), 5)
    goal0 = pos[0:5].mean(0)  # mean distance to it: (0.8+0.4+0+0.4+0.8)/5 = 0.48
    goals = np.array([goal0, [100.0, 100.0]])
    env.reset(seed=0, options={"positions": pos, "goals": goals, "learner_robots": [2]})
    _, rew, term, trunc, info = env.step({"learner_0": GOAL_ACTION})
    assert info["learner_0"]["outcome"] == SUCCESS
    assert term["learner_0"] and not trunc["learner_0"] and rew["learner_0"] == 1.0
    assert info["learner_0"]["group_distance_to_goal"] < 1.5


def test_timeout_truncates():
    env = make(max_steps=3)
    pos = far(10)
    pos[0:5] = cluster((0.0, 0.0), 5)
    goals = np.array([[0.8, 30.0], [100.0, 100.0]])
    env.reset(seed=0, options={"positions": pos, "goals": goals, "learner_robots": [2]})
    for t in range(3):
        _, _, term, trunc, info = env.step({"learner_0": GOAL_ACTION})
        assert not term["learner_0"]
        assert trunc["learner_0"] == (t == 2)
    assert info["learner_0"]["outcome"] == TIMEOUT
    assert env.agents == [] and env.episode_over


@pytest.mark.parametrize(("action_deg", "sign"), [(None, 1), (-90.0, -1)])
def test_shaping_reward_sign(action_deg, sign):
    env = make(max_steps=50)
    pos = far(10)
    pos[0:5] = cluster((0.0, 0.0), 5)
    goals = np.array([[0.8, 30.0], [100.0, 100.0]])  # straight up from the learner
    env.reset(seed=0, options={"positions": pos, "goals": goals, "learner_robots": [2]})
    act = GOAL_ACTION if action_deg is None else sector_towards(action_deg)
    _, rew, term, _, info = env.step({"learner_0": act})
    assert info["learner_0"]["outcome"] == 0 and not term["learner_0"]
    assert rew["learner_0"] == pytest.approx(sign * 1.0 / 50)


def test_finished_learner_robot_is_handed_to_scripted_policy():
    env = make(n_learners=2, max_steps=100)
    pos = far(10)
    pos[0] = (0.0, 0.0)  # learner_0 alone: lost at once
    pos[5:10] = cluster((10.0, 0.0), 5)
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0, 6]})
    env.step({"learner_0": 0, "learner_1": GOAL_ACTION})
    assert env.agents == ["learner_1"]
    p_before = env.positions[0]
    # Actions for finished agents are ignored, not an error.
    _, rew, _, _, info = env.step({"learner_0": 3, "learner_1": GOAL_ACTION})
    assert set(rew) == {"learner_1"} and set(info) == {"learner_1"}
    # Robot 0 now follows the scripted policy: it heads to its group's goal.
    moved = env.positions[0] - p_before
    to_goal = env.goals[0] - p_before
    assert np.dot(moved, to_goal) > 0


@pytest.mark.parametrize(
    ("fields", "outcomes"),
    [
        (dict(n_groups=2, robots_per_group=5), {SUCCESS, COLLISION, LOST, CAPTURED}),
        (dict(n_groups=4, robots_per_group=5, sensing="global"), {CAPTURED}),
        (dict(n_groups=2, robots_per_group=5, map="doorway"), {Outcome.OBSTACLE}),
    ],
    ids=["local", "global", "doorway"],
)
def test_public_judge_gives_the_episodes_outcomes_on_real_episodes(fields, outcomes):
    # What a caller with an env's public arrays gets from judge_robots is
    # what the step core judged for its learners (TIMEOUT is the clock's).
    env = segswarm.parallel_env(max_steps=150, n_learners=4, **fields)
    cfg, rng, seen = env.config, np.random.default_rng(0), set()
    for seed in range(4):
        env.reset(seed=seed)
        while env.agents:
            live = env.live_agents
            # Mostly for the goal, so that some learners arrive.
            acts = {
                a: GOAL_ACTION if rng.random() < 0.8 else int(rng.integers(Q + 1))
                for a in live
            }
            infos = env.step(acts)[4]
            robots = env.learner_robots[[env.possible_agents.index(a) for a in live]]
            sensed = learner_sensor(
                robots, env.groups, env.neighbors, cfg.r1, cfg.n_sectors
            )
            got = judge_robots(
                robots,
                env.groups,
                contacts=env.last_contacts,
                obstacle_contacts=env.last_obstacle_contacts,
                has_mate=sensed.has_mate,
                other_sectors=sensed.other_sectors,
                group_goal_distance=group_goal_distance(
                    env.positions, env.groups, env.goals
                ),
                r2=cfg.r2,
                n_sectors=cfg.n_sectors,
            )
            want = np.array([infos[a]["outcome"] for a in live])
            np.testing.assert_array_equal(got, np.where(want == TIMEOUT, 0, want))
            seen.update(want.tolist())
    assert outcomes <= seen
