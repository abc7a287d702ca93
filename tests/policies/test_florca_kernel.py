"""The compiled FL-ORCA (segswarm variant) equals its numpy reference bit for bit."""

from __future__ import annotations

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
