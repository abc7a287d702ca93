"""The teammate zoo: registered, deterministic, drawn per episode; potentials."""

from __future__ import annotations

import math

import numpy as np
import pytest

import segswarm
from segswarm.policies import POLICIES, make_policy, zoo
from segswarm.policies.base import SwarmView
from segswarm.policies.potential import PotentialConfig, PotentialPolicy
from segswarm.sim.neighbors import find_neighbors
from segswarm.vector import SegregationVectorEnv

MEMBERS = sorted({*zoo.TRAIN, *zoo.TEST})


def test_the_zoo_has_eight_members_split_in_two():
    assert len(MEMBERS) >= 8
    assert not set(zoo.TRAIN) & set(zoo.TEST)
    assert set(MEMBERS) <= set(POLICIES)


@pytest.mark.parametrize("name", MEMBERS)
def test_every_member_is_a_policy_whose_defaults_can_be_changed(name):
    env = segswarm.parallel_env(n_groups=2, robots_per_group=4, scripted_policy=name)
    cfg = env.config.policy_config()
    assert cfg == POLICIES[name].config_cls()
    env.reset(seed=0)
    for _ in range(5):
        env.step({"learner_0": 8})
    field = next(iter(cfg.as_dict()))
    params = {field: cfg.as_dict()[field]}
    assert segswarm.parallel_env(scripted_policy=name, policy_params=params).config


def test_member_defaults_differ_from_their_base():
    assert make_policy("fl-orca-paper").config.variant == "paper"
    assert make_policy("fl-orca-slow").config.speed_factor == 0.7
    assert make_policy("goal-orca-flock").config.cohesion == 2.0


def run(env, seed, steps=120):
    env.reset(seed=seed)
    chosen = [env.teammate]
    trace = []
    for _ in range(steps):
        if env.episode_over:
            env.reset()
            chosen.append(env.teammate)
        env.step({"learner_0": 8})
        trace.append(env.state().copy())
    return chosen, np.stack(trace)


def test_teammates_are_drawn_by_the_env_generator_deterministically():
    kw = dict(n_groups=2, robots_per_group=4, teammates=zoo.TEST, max_steps=30)
    a, b = segswarm.parallel_env(**kw), segswarm.parallel_env(**kw)
    ca, ta = run(a, 11)
    cb, tb = run(b, 11)
    assert ca == cb and np.array_equal(ta, tb)
    seen = {run(a, s, steps=1)[0][0] for s in range(20)}
    assert seen == set(zoo.TEST)  # every member gets drawn


def test_one_teammate_is_the_plain_policy_draw_free():
    a = segswarm.parallel_env(teammates=("potential",))
    b = segswarm.parallel_env(scripted_policy="potential")
    assert np.array_equal(run(a, 4, 40)[1], run(b, 4, 40)[1])


def test_the_scene_does_not_depend_on_the_teammates():
    a = segswarm.parallel_env(teammates=zoo.TRAIN)
    b = segswarm.parallel_env()
    a.reset(seed=9)
    b.reset(seed=9)
    assert np.array_equal(a.positions, b.positions)


def test_teammates_are_validated():
    with pytest.raises(ValueError, match="teammates"):
        segswarm.parallel_env(teammates=("fl-orca", "nobody"))
    with pytest.raises(ValueError, match="repeat"):
        segswarm.parallel_env(teammates=("fl-orca", "fl-orca"))
    with pytest.raises(ValueError, match="defaults"):
        segswarm.parallel_env(teammates=zoo.TRAIN, policy_params={"orca_tau": 2.0})


@pytest.mark.parametrize(
    "kw",
    [
        # Each world draws its own teammate per episode (its scripted policy
        # steps alone), so world b is the lone env seeded 5 + b, resets included.
        {"teammates": zoo.TRAIN, "robots_per_group": 4, "max_steps": 30},
        # On a map each world's robots follow its routes around its obstacles.
        {"map": "doorway", "robots_per_group": 4, "max_steps": 30},
    ],
    ids=["teammates", "doorway"],
)
def test_vector_worlds_with_own_policies_equal_lone_envs(kw):
    venv = SegregationVectorEnv(2, **kw)
    solo = [segswarm.parallel_env(**kw) for _ in range(2)]
    obs, _ = venv.reset(seed=5)
    for b, e in enumerate(solo):
        o, _ = e.reset(seed=5 + b)
        assert np.array_equal(obs[b], o["learner_0"])
    drawn = set()
    for t in range(75):  # two resets and more
        acts = np.array([t % 9, (t * 5) % 9])
        obs, rew, term, trunc, _ = venv.step(acts)
        for b, e in enumerate(solo):
            o, r, te, tr, _ = e.step({"learner_0": int(acts[b])})
            assert rew[b] == r["learner_0"] and term[b] == te["learner_0"]
            assert trunc[b] == tr["learner_0"]
            drawn.add(e.teammate)
            if not e.agents:
                o, _ = e.reset()
            assert np.array_equal(obs[b], o["learner_0"])
    if "teammates" in kw:
        assert len(drawn) > 1, "the episodes must draw different teammates"


def potential_view(positions, groups, goals):
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0]
    return SwarmView(
        positions=pos,
        velocities=np.zeros((n, 2)),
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


def test_potential_spring_pulls_a_far_mate_and_pushes_a_near_one():
    # No goal pull: goal_gain 0. Robot 0's mate 1.0 m to its right (rest 0.4):
    # pulled towards it, (1.0 - 0.4) = 0.6 along +x. At 0.2 m: pushed, -0.2.
    policy = PotentialPolicy(PotentialConfig(goal_gain=0.0))
    far = potential_view([[0, 0], [1.0, 0]], [0, 0], [[5.0, 0.0]])
    near = potential_view([[0, 0], [0.2, 0]], [0, 0], [[5.0, 0.0]])
    np.testing.assert_allclose(policy.preferred(far)[0], [0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(policy.preferred(near)[0], [-0.2, 0.0], atol=1e-12)


def test_potential_repels_other_groups_turned_to_the_right():
    # Robot 0 heads for +x; another group's robot 0.75 m ahead pushes it back,
    # (1 - 0.75/1.5) = 0.5 along -x, times other_gain 2: norm 1, turned 30
    # degrees counterclockwise, to 210 degrees: back and to robot 0's right (-y).
    policy = PotentialPolicy(PotentialConfig(goal_gain=0.0, same_gain=0.0))
    v = potential_view([[0, 0], [0.75, 0]], [0, 1], [[5.0, 0.0], [-5.0, 0.0]])
    out = policy.preferred(v)
    a = math.radians(180.0 + 30.0)
    np.testing.assert_allclose(out[0], [math.cos(a), math.sin(a)], atol=1e-12)
    # Robot 1, facing -x, is pushed to its own right too (+y).
    assert out[1, 1] > 0


def test_an_env_with_teammates_pickles_with_its_draw_state():
    import pickle

    env = segswarm.parallel_env(n_groups=2, robots_per_group=3, teammates=zoo.TEST)
    env.reset(seed=2)
    twin = pickle.loads(pickle.dumps(env))
    env.reset()
    twin.reset()
    assert env.teammate == twin.teammate
    assert np.array_equal(env.positions, twin.positions)
