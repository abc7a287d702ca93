"""Robots against static obstacles: no tunnelling, contacts counted per obstacle."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from segswarm.sim.obstacles import Circle, Map, Polygon, Segment, obstacle_distance
from segswarm.sim.world import World

RADIUS = 0.1
SLOP = 1e-3
DT = 0.1
SUBSTEPS = 2
# The fastest speed the config accepts: speed*dt/substeps = robot_radius/2.
SPEED = 0.5 * RADIUS * SUBSTEPS / DT

WALLS = Map(
    "walls",
    (
        Segment((0.0, -3.0), (0.0, 3.0), 0.0),  # a thin wall
        Polygon(((3.0, -2.0), (4.0, -2.0), (4.0, 2.0), (3.0, 2.0))),
        Circle((-3.0, 0.0), 0.4),
    ),
)


@pytest.mark.parametrize("target", [0, 1, 2])
@pytest.mark.parametrize("angle", [0.0, 20.0, 40.0])
def test_driven_into_an_obstacle_a_robot_stops_at_it(target, angle):
    # Robots 0.6 m from the obstacle, driven into it at the fastest speed
    # for 20 steps (2 m: far through it, were it not there).
    start = {0: (-0.6, 0.0), 1: (2.4, 0.0), 2: (-2.4, 0.0)}[target]
    heading = {0: 1.0, 1: 1.0, 2: -1.0}[target]
    a = np.radians(angle)
    vel = SPEED * np.array([[heading * np.cos(a), np.sin(a)]])
    w = World(np.array([start]), RADIUS, SLOP, WALLS)
    touched = set()
    for _ in range(20):
        pairs = w.step(vel, DT, SUBSTEPS)
        assert pairs.shape == (0, 2)
        d, _ = obstacle_distance(WALLS, w.positions)
        assert d.min() >= RADIUS - SLOP  # never in, never through
        touched |= {tuple(x) for x in w.obstacle_contacts.tolist()}
    assert touched == {(0, target)}
    # It stayed on its own side of a wall (a disc it may slide around).
    x = w.positions[0, 0]
    assert {0: x < 0.0, 1: x < 3.0, 2: True}[target]


def test_free_motion_is_unchanged_and_contact_free():
    # Parallel to the thin wall at 0.3 m: it moves exactly v*dt per step.
    vel = np.array([[0.0, SPEED]])
    w = World(np.array([[0.3, -2.0]]), RADIUS, SLOP, WALLS)
    plain = World(np.array([[0.3, -2.0]]), RADIUS, SLOP)
    for _ in range(10):
        w.step(vel, DT, SUBSTEPS)
        plain.step(vel, DT, SUBSTEPS)
        assert w.obstacle_contacts.shape == (0, 2)
    np.testing.assert_array_equal(w.positions, plain.positions)


def test_robot_pairs_still_reported_with_obstacles():
    pos = np.array([[-1.0, 0.0], [-0.6, 0.0]])
    vel = np.array([[SPEED, 0.0], [SPEED, 0.0]])
    w = World(pos, RADIUS, SLOP, WALLS)
    seen_pairs, seen_obs = set(), set()
    for _ in range(20):
        seen_pairs |= {tuple(x) for x in w.step(vel, DT, SUBSTEPS).tolist()}
        seen_obs |= {tuple(x) for x in w.obstacle_contacts.tolist()}
    assert seen_obs == {(1, 0)}  # the front robot meets the wall
    assert seen_pairs == {(0, 1)}  # the rear one meets the front one
    # Squeezed against the wall, the pair keeps within two slops of touching.
    assert np.linalg.norm(w.positions[0] - w.positions[1]) >= 2 * RADIUS - 2 * SLOP


def test_empty_map_adds_nothing():
    pos = np.array([[0.0, 0.0], [0.5, 0.0]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0]])
    a = World(pos, RADIUS, SLOP, Map("empty"))
    b = World(pos, RADIUS, SLOP)
    for _ in range(5):
        np.testing.assert_array_equal(a.step(vel, DT, 2), b.step(vel, DT, 2))
    np.testing.assert_array_equal(a.positions, b.positions)
    assert len(a.space.bodies) == len(b.space.bodies)


def test_pickled_world_with_obstacles_steps_the_same():
    vel = np.array([[SPEED, 0.0]])
    w = World(np.array([[-0.3, 0.0]]), RADIUS, SLOP, WALLS)
    w.step(vel, DT, SUBSTEPS)
    w2 = pickle.loads(pickle.dumps(w))
    for _ in range(5):
        w.step(vel, DT, SUBSTEPS)
        w2.step(vel, DT, SUBSTEPS)
    np.testing.assert_array_equal(w.positions, w2.positions)
    np.testing.assert_array_equal(w.obstacle_contacts, w2.obstacle_contacts)
    assert w2.obstacle_contacts.tolist() == [[0, 0]]
