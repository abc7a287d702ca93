"""A PPO configuration small enough to train in a test (a second or two)."""

from __future__ import annotations

from typing import Any

TINY = {
    "worlds": 8,
    "frames_per_batch": 200,
    "epochs": 1,
    "minibatch_size": 64,
    "eval_episodes": 0,
    "progress": False,
    "tensorboard": False,
}


def tiny_ppo(**fields: Any) -> Any:
    """``MARLPPOConfig`` at test size; ``fields`` set the rest or override."""
    from baselines.learners.ppo import MARLPPOConfig

    return MARLPPOConfig(**{**TINY, **fields})
