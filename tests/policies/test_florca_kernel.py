"""The compiled FL-ORCA (segswarm variant) equals its numpy reference bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import segswarm
from segswarm.policies.florca import FLOrcaPolicy

CASES = [
    # (groups, robots, learners, env fields)
    (3, 10, 0, {}),
    (8, 10, 0, {}),
    (3, 10, 1, {}),
    (2, 5, 2, {"learner_in_group": "full", "learner_in_others": "none"}),
    (4, 6, 1, {"group_speeds": (0.5, 1.0, 0.8, 1.2), "substeps": 3}),
    (3, 10, 0, {"policy_params": {"cohesion_slack": 0.0, "arrival_radius": 2.0}}),
    (3, 10, 0, {"policy_params": {"veer_full": 0.5, "speed_factor": 0.7}}),
    # A group whose every robot is a learner: its shares fall back to all of them.
    (2, 3, 3, {"learner_groups": (0, 0, 0)}),
]


@pytest.mark.parametrize(("groups", "robots", "learners", "fields"), CASES)
def test_kernel_and_reference_agree_on_every_step(
    monkeypatch, groups, robots, learners, fields
):
    # Each step's swarm goes through both, from the same last-step flags: the
    # velocities and the new flags must match to the last bit.
    compared = []
    kernel = FLOrcaPolicy._segswarm

    def both(self, view):
        last = self.conflict.copy()
        want = self._segswarm_reference(view)
        want_flags = self.conflict.copy()
        self.conflict = last
        got = kernel(self, view)
        compared.append(
            want.tobytes() == got.tobytes()
            and want_flags.tobytes() == self.conflict.tobytes()
        )
        return got

    monkeypatch.setattr(FLOrcaPolicy, "_segswarm", both)
    env = segswarm.parallel_env(
        n_groups=groups,
        robots_per_group=robots,
        n_learners=learners,
        max_steps=150,
        **fields,
    )
    env.reset(seed=groups + robots)
    while not env.episode_over:
        env.step(dict.fromkeys(env.agents, 2))
    assert compared and all(compared), compared.count(False)


def test_the_flags_the_kernel_sets_decide_the_next_step():
    # Against an oncoming group, some robot is flagged at some step: the flags
    # carry into the next step's veer (the reference would veer the same).
    env = segswarm.parallel_env(n_groups=2, robots_per_group=10, n_learners=0)
    env.reset(seed=0)
    policy = env.episode.policy
    flagged = 0
    for _ in range(120):
        env.step({})
        flagged = max(flagged, int(np.count_nonzero(policy.conflict)))
    assert flagged > 0


def _random_view(seed, n=40, m=4):
    from tests.policies.test_learner_switches import view

    rng = np.random.default_rng(seed)
    pos = rng.uniform(-3, 3, size=(n, 2))
    groups = rng.integers(0, m, size=n).astype(np.int64)
    # Goals near the robots, so that many are inside the arrival radius.
    goals = rng.uniform(-2, 2, size=(m, 2))
    pos[0] = goals[groups[0]] + [0.05, -0.02]  # one robot at its goal
    pos[1] = goals[groups[1]] + [4.0, 4.0]  # one far from it
    controlled = rng.random(n) < 0.85
    return dataclasses.replace(
        view(pos, groups, goals, controlled, rng.uniform(-1, 1, size=(n, 2))),
        speeds=rng.uniform(0.3, 1.7, size=n),
        group_member=controlled & (rng.random(n) < 0.9),
    )


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(
    "params",
    [
        {"arrival_radius": 2.5, "veer_full": 0.3, "speed_factor": 0.7},
        {"arrival_radius": 0.8, "veer_full": 0.07, "cohesion_slack": 0.0},
        {
            "veer_angle": 80.0,
            "veer_full": 0.6,
            "cohesion_slack": 0.4,
            "arrival_radius": 1.5,
        },
    ],
)
def test_kernel_equals_reference_on_random_views(seed, params):
    # Per-robot speeds other than 1, many robots inside the arrival radius and
    # a partly flagged last step: the terms recorded episodes rarely reach.
    from segswarm.policies.florca import FLOrcaConfig

    view = _random_view(seed)
    last = np.random.default_rng(100 + seed).random(view.positions.shape[0]) < 0.4
    results = []
    for method in ("_segswarm_reference", "_segswarm"):
        policy = FLOrcaPolicy(FLOrcaConfig(**params))
        policy.reset(view.positions.shape[0])
        policy.conflict = last.copy()
        pref = getattr(policy, method)(view)
        results.append((pref.tobytes(), policy.conflict.tobytes()))
    assert results[0] == results[1]
    inside = np.linalg.norm(view.goals[view.groups] - view.positions, axis=1) < (
        params.get("arrival_radius", view.r1)
    )
    assert inside.any() and (~inside).any()
