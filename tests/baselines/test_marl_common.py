"""Teams, the masked rollout and the masked targets, on constructed episodes.

The staggered scene (``conftest.staggered``) makes learner_0 lost at its first
step while learner_1 keeps going: nothing learner_0 "does" afterwards may reach
a loss or a target.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.teams import (  # noqa: E402 - after the importorskip
    Team,
    finished_episodes,
    masked_gae,
    q_targets,
)
from segswarm.sim.outcomes import Outcome  # noqa: E402


def test_team_names_round_trip_and_validate():
    assert Team.parse("10x3/k3/one-group").name == "10x3/k3/one-group"
    assert Team.parse("5x2/k2").placement == "one-per-group"
    assert Team.parse("5x2/k2").env_fields() == {
        "robots_per_group": 5,
        "n_groups": 2,
        "n_learners": 2,
        "learner_placement": "one-per-group",
    }
    with pytest.raises(ValueError, match="placement"):
        Team.parse("5x2/k2/everywhere")
    with pytest.raises(ValueError, match="learners"):
        Team.parse("5x2/k11")
    with pytest.raises(ValueError, match="SETUP/kK"):
        Team.parse("5x2")


def test_rollout_masks_a_learner_after_it_finishes(staggered):
    data = staggered
    active, nxt = data["active"], data["next"]
    # Episode 1: rows 0-5 (max_steps=6); episode 2 starts at row 6.
    assert active[:7, 0].tolist() == [True] + [False] * 5 + [True]
    assert active[:7, 1].all()
    assert nxt["terminated"][0, 0] and nxt["reward"][0, 0] == -1.0
    assert torch.all(nxt["reward"][1:6, 0] == 0)
    assert not nxt["active"][0, 0]
    # learner_1 is truncated at max_steps: not terminated, so it will bootstrap.
    assert nxt["truncated"][5, 1] and not nxt["terminated"][5, 1]
    assert nxt["done"][:6].tolist() == [False] * 5 + [True]
    assert not nxt["active"][5].any(), "nobody acts past the episode's end"
    outcomes, returns = finished_episodes(data)
    assert outcomes[0] == [Outcome.LOST, Outcome.TIMEOUT]
    assert returns[0][0] == pytest.approx(-1.0)
    assert returns[0][1] == pytest.approx(float(nxt["reward"][:6, 1].sum()))


def test_q_targets_stop_at_each_learners_end():
    reward = torch.tensor([[-1.0, 0.001], [0.0, 0.001], [0.0, 1.0]])
    terminated = torch.tensor([[True, False], [True, False], [True, True]])
    active = torch.tensor([[True, True], [False, True], [False, True]])
    nv = torch.tensor([[5.0, 2.0], [7.0, 3.0], [9.0, 4.0]])
    g = 0.5
    ind = q_targets(reward, terminated, active, nv, g)
    assert ind[0].tolist() == pytest.approx([-1.0, 0.001 + 0.5 * 2.0], abs=1e-6)
    assert ind[1, 1] == pytest.approx(0.001 + 0.5 * 3.0, abs=1e-6)
    assert ind[2, 1] == pytest.approx(1.0)
    # VDN: team reward of the active learners + the sum of those that go on.
    vdn = q_targets(reward, terminated, active, nv, g, mixer=lambda v: v.sum(-1))
    assert vdn.tolist() == pytest.approx(
        [-0.999 + 0.5 * 2.0, 0.001 + 0.5 * 3.0, 1.0], abs=1e-6
    )
    # A mixer with a bias must not bootstrap when nobody goes on (row 2).
    biased = q_targets(
        reward, terminated, active, nv, g, mixer=lambda v: v.sum(-1) + 100
    )
    assert biased[2] == pytest.approx(1.0)
    assert biased[0] == pytest.approx(-0.999 + 0.5 * 102.0, abs=1e-5)


def test_masked_gae_matches_hand_returns_and_does_not_cross_episodes():
    # Two learners, two episodes in one batch: rows 0-2, then 3-4 (batch cut).
    g, lam = 0.9, 1.0
    reward = np.array([[1, 1], [0, 1], [0, 2], [3, 4], [5, 6]], np.float32)
    active = np.array([[1, 1], [0, 1], [0, 1], [1, 1], [1, 1]], bool)
    term = np.array([[1, 0], [0, 0], [0, 1], [0, 0], [0, 0]], bool)
    nact = np.array([[0, 1], [0, 1], [0, 0], [1, 1], [1, 1]], bool)
    value = np.zeros((5, 2), np.float32)
    nval = np.zeros((5, 2), np.float32)  # V(next) = V(row t + 1) = 0 ...
    nval[4] = 10.0  # ... except past the batch cut, where it bootstraps
    adv, ret = masked_gae(reward, value, nval, term, active, nact, g, lam)
    assert ret[:, 0].tolist() == pytest.approx(
        [1.0, 0.0, 0.0, 3 + g * (5 + g * 10), 5 + g * 10]
    )
    assert ret[:, 1].tolist() == pytest.approx(
        [1 + g * (1 + g * 2), 1 + g * 2, 2.0, 4 + g * (6 + g * 10), 6 + g * 10]
    )
    assert np.all(adv[~active] == 0)
    # lam = 0: one-step TD errors.
    adv0, _ = masked_gae(reward, value, nval, term, active, nact, g, 0.0)
    assert adv0[1, 1] == pytest.approx(1.0) and adv0[4, 1] == pytest.approx(6 + g * 10)
