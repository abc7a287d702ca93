"""Shared fixtures: small envs and scene builders."""

from __future__ import annotations

import numpy as np
import pytest

import segswarm


def far_positions(n: int, start: float = 50.0, pitch: float = 5.0) -> np.ndarray:
    """Positions far from each other and from the origin (out of everyone's r2)."""
    return np.stack([start + pitch * np.arange(n), np.full(n, start)], axis=1)


@pytest.fixture(name="far")
def far_fixture():
    """The far_positions helper, as a fixture (tests need no package import)."""
    return far_positions


@pytest.fixture
def small_env():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, max_steps=200)
    yield env
    env.close()
