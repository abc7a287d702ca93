"""The ceiling evaluator (baselines.scoring.ceiling) on constructed scenes."""

from __future__ import annotations

import numpy as np
import pytest

import segswarm
from baselines.common import Setup
from baselines.scoring.ceiling import (
    evaluate_ceiling,
    nearest_actions,
    run_seat_episode,
)
from segswarm.sim.outcomes import Outcome

# One group of three on the x axis, 6 m from its goal; the seat is robot 2.
TRIO = {
    "positions": [[-3.0, 0.0], [-3.0, 0.4], [-3.35, 0.2]],
    "groups": [0, 0, 0],
    "goals": [[3.0, 0.0]],
    "learner_robots": [2],
}


def trio_env(**fields):
    return segswarm.parallel_env(n_groups=1, robots_per_group=3, **fields)


@pytest.mark.parametrize("discrete", [False, True])
def test_the_scripted_seat_travels_with_its_group_to_success(discrete):
    rec = run_seat_episode(trio_env(), 0, discrete=discrete, options=TRIO)
    assert rec.outcome == Outcome.SUCCESS
    assert 30 < rec.steps < 200  # 6 m at <= 1 m/s, dt 0.1: at least ~45 steps
    assert rec.ret > 0.9  # +1 at the end, shaping on the way


def test_a_seat_far_from_its_mates_is_judged_lost_by_the_env_rule():
    far = {**TRIO, "positions": [[-3.0, 0.0], [-3.0, 0.4], [0.0, 0.0]]}
    rec = run_seat_episode(trio_env(), 0, options=far)
    assert rec.outcome == Outcome.LOST and rec.steps == 1


def test_one_seat_step_moves_the_seat_at_its_scripted_velocity():
    # What run_seat_episode does in a step, checked against the physics: the
    # seat's robot moves by dt times its row of the scripted velocities.
    env = trio_env()
    env.reset(seed=0, options=TRIO)
    ep = env.episode
    for _ in range(10):  # under way: the group has spread and accelerated
        scripted = ep.scripted_velocities()
        before = env.positions[2]
        vel = ep.command(scripted, np.array([0]), np.zeros(1, np.intp))
        vel[2] = scripted[2]
        ep.advance(vel)
        step = env.positions[2] - before
        np.testing.assert_allclose(step, 0.1 * scripted[2], atol=1e-9)
    assert np.linalg.norm(scripted[2]) > 0.5


def test_nearest_actions_snaps_to_the_action_set():
    env = trio_env(action_set="sectors+stay")
    env.reset(seed=0, options=TRIO)
    ep = env.episode
    learners = np.array([0, 0, 0])
    want = np.array([[0.3, 1.0], [0.01, 0.0], [-1.0, -0.1]])
    # 73 deg: sector 5 (centre 67.5); a crawl: stay (action 8); -x a bit
    # down: sector 0 (centre -157.5).
    assert nearest_actions(ep, learners, want).tolist() == [5, 8, 0]
    env = trio_env()
    env.reset(seed=0, options=TRIO)
    to_goal = np.array([[1.0, 0.0]])
    assert nearest_actions(env.episode, np.array([0]), to_goal).tolist() == [8]


def test_evaluate_ceiling_is_seeded_like_evaluate():
    a = evaluate_ceiling(Setup(4, 2), 3, seed=7, task="reciprocal")
    b = evaluate_ceiling(Setup(4, 2), 3, seed=7, task="reciprocal")
    assert a == b and [r.seed for r in a] == [7, 8, 9]


def test_the_ceiling_drives_one_seat_only():
    with pytest.raises(ValueError, match="one learner"):
        run_seat_episode(segswarm.parallel_env(n_learners=2), 0)
