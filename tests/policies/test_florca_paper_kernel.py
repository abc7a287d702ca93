"""The compiled paper rules equal the numpy reference bit for bit."""

from __future__ import annotations

import pytest

import segswarm
import segswarm.policies.florca as florca
from segswarm.policies import florca_paper


@pytest.mark.parametrize(
    ("groups", "robots", "learners"), [(3, 10, 0), (8, 10, 0), (3, 10, 1), (2, 5, 2)]
)
def test_kernel_and_reference_agree_on_every_step(
    monkeypatch, groups, robots, learners
):
    # Each step's swarm goes through both: the reference first (its separation
    # noise drawn from the episode's generator, which is then rewound), the
    # kernel second; velocities and both flags must match to the last bit.
    # Learners (whose robots flocking may ignore) move by fixed actions.
    compared = []

    def both(view, cfg, last_free_view, last_follower):
        state = view.rng.bit_generator.state
        want = florca_paper.paper_preferred_reference(
            view, cfg, last_free_view, last_follower
        )
        view.rng.bit_generator.state = state
        got = florca_paper.paper_preferred(view, cfg, last_free_view, last_follower)
        compared.append(
            all(a.tobytes() == b.tobytes() for a, b in zip(want, got, strict=True))
        )
        return got

    monkeypatch.setattr(florca, "paper_preferred", both)
    env = segswarm.parallel_env(
        n_groups=groups,
        robots_per_group=robots,
        n_learners=learners,
        policy_params={"variant": "paper"},
        learner_in_group="full",
        max_steps=150,
    )
    env.reset(seed=groups)
    while not env.episode_over:
        env.step(dict.fromkeys(env.agents, 2))
    # Without learners the episode runs its 150 steps; learners that walk off
    # end theirs within a few dozen.
    assert len(compared) >= (150 if not learners else 15) and all(compared)
