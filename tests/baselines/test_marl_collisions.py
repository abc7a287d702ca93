"""Whom learners collide with, on a constructed scene."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from baselines.studies.marl.collisions import collision_partners
from baselines.teams import Team


def scene():
    # Two learners of one group side by side, a mate nearby so neither is lost.
    pos = np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)
    pos[0], pos[1], pos[2] = (0.0, 0.0), (0.3, 0.0), (0.0, 0.8)
    return {"positions": pos, "learner_robots": [0, 1]}


def test_learners_charging_each_other_collide_with_a_learner():
    def charge(obs):
        return np.array([4, 0])  # sector 4's centre points to +x, sector 0's to -x

    counts = collision_partners(
        charge, Team.parse("5x2/k2/one-group"), 1, options=scene()
    )
    assert counts == {"learner": 2, "scripted": 0, "episodes": 1}


def test_learners_heading_apart_collide_with_nobody():
    def part(obs):
        return np.array([0, 4])

    counts = collision_partners(
        part, Team.parse("5x2/k2/one-group"), 1, options=scene()
    )
    assert counts["learner"] == counts["scripted"] == 0
