"""Kickstarting a policy network from a rule: behaviour cloning before RL.

The searched floor is the best memoryless rule known on a task. Whether
reinforcement learning can *improve* on it is a question apart from whether
it can find it from scratch: a learner given the rule as its starting point
(Schmitt et al. 2018 call it kickstarting; here the plain form) first fits its
actor to the rule's actions on states the rule visits, then learns as usual.

:func:`rule_pairs` runs a :class:`~baselines.scoring.rules.RulePolicy` in
the learner's seat of batched worlds (one learner each) and returns the
(observation, action) pairs; :func:`fit_actor` fits an actor's logits to them
by cross-entropy. The rule's steps are interaction like any other: a learner
that uses them counts them in its frames. Each world's first episode is
seeded from the run's seed in the training range
(:data:`baselines.scoring.search.TRAIN_SEEDS` and above, apart from every test
episode); later ones follow from it, as the vector env resets a world.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from baselines.scoring.rules import STARTS_FILE, RulePolicy, kickstart_rule
from baselines.scoring.search import HELD_OUT_SEEDS, TRAIN_SEEDS
from segswarm.config import SegregationConfig
from segswarm.vector import SegregationVectorEnv

#: Where a kickstarted learner's rule comes from: ``"prior"`` is the task's
#: stored rule (:func:`baselines.scoring.rules.kickstart_rule`).
RULES = ("", "prior")


def task_rule(task: str, config: SegregationConfig) -> RulePolicy:
    """The task's stored rule, acting in ``config``'s world.

    A ``ValueError`` names the task and the file where none is stored (the
    family's default weights are not a searched rule).
    """
    vector = kickstart_rule(task)
    if vector is None:
        raise ValueError(
            f"kickstart: no searched rule is stored for task {task!r} in {STARTS_FILE}"
        )
    return RulePolicy.for_config(vector, config)


def rule_pairs(
    rule: RulePolicy,
    config: SegregationConfig,
    steps: int,
    seed: int,
    worlds: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` (observation, action) pairs of ``rule`` driving one learner.

    Args:
        rule: The rule in the learner's seat.
        config: The world (exactly one learner).
        steps: Pairs to collect (learner steps).
        seed: Seeds the episodes' reset seeds, drawn in the training range.
        worlds: Batched worlds stepped together.

    Returns:
        ``(obs, actions)``: ``(steps, obs_size)`` float32 and ``(steps,)`` int64.
    """
    if config.num_learners != 1:
        raise ValueError(
            f"kickstarting from a rule needs one learner per world: got "
            f"{config.num_learners}"
        )
    if steps < 1:
        raise ValueError(f"steps must be >= 1: got {steps}")
    rng = np.random.default_rng(seed)
    venv = SegregationVectorEnv(worlds, config)
    obs_out: list[np.ndarray] = []
    act_out: list[np.ndarray] = []
    try:
        seeds = [int(s) for s in rng.integers(TRAIN_SEEDS, HELD_OUT_SEEDS, worlds)]
        obs, _ = venv.reset(seed=seeds)
        got = 0
        while got < steps:
            act = rule.act(obs)
            obs_out.append(np.asarray(obs, dtype=np.float32).copy())
            act_out.append(np.asarray(act, dtype=np.int64))
            got += len(act)
            # finished worlds reset themselves (the vector env's auto-reset)
            obs, *_ = venv.step(act)
    finally:
        venv.close()
    return np.concatenate(obs_out)[:steps], np.concatenate(act_out)[:steps]


def fit_actor(
    actor: nn.Module,
    obs: np.ndarray,
    actions: np.ndarray,
    *,
    epochs: int,
    batch_size: int,
    lr: float,
    generator: torch.Generator,
) -> float:
    """Fit ``actor``'s logits to ``actions`` (cross-entropy); the share it matches.

    The last number is the actor's greedy agreement with the rule on all the
    pairs after fitting.
    """
    x = torch.as_tensor(obs, dtype=torch.float32)
    y = torch.as_tensor(actions, dtype=torch.int64)
    opt = torch.optim.Adam(actor.parameters(), lr=lr)
    loss_fn = nn.CrossEntropyLoss()
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        for start in range(0, len(x), batch_size):
            idx = order[start : start + batch_size]
            loss = loss_fn(actor(x[idx]), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        return float((actor(x).argmax(dim=1) == y).float().mean())


__all__ = ["RULES", "fit_actor", "rule_pairs", "task_rule"]
