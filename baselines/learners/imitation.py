"""An observation-limited reference: the scripted policy imitated (DAgger, torch).

The scripted swarm's policy in the learner's seat (the suite's ``ceiling``)
reads privileged state: every robot's position and velocity. How far can a
policy get that reads only what the learner reads? This learner imitates the
scripted policy, snapped to the task's actions (the ``ceiling_discrete``
policy, :func:`baselines.scoring.ceiling.nearest_actions`), from the learner's
own observation: a classifier (the Q-network shape of the other learners,
:func:`baselines.learners.nets.build_qnet`, trained with cross-entropy) on
(observation, expert action) pairs, collected by DAgger (Ross, Gordon and
Bagnell 2011): round 0 lets the expert drive the seat, every later round lets
the current classifier drive while the expert labels each state it visits,
and the classifier is refit on everything seen so far. ``total_frames`` is the
number of labelled seat steps over all rounds, split evenly among them.

It is a *reference*, not a floor: its teacher reads privileged state at
training time (the tested policy does not). Its score says what a memoryless
learner could reach by matching the scripted policy; a gap between it and the
scripted policy is what memory or more sensing would have to close.

Training episodes are seeded from the run's seed in the range above every test
seed (as the searched floor's). Registered as ``imitation``; the checkpoint
(``segswarm-imitation-v1``) holds the network, acting greedily.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

import segswarm
from baselines.common import (
    Setup,
    add_dataclass_args,
    dataclass_from_args,
    field_,
    resolve_observation,
    world_fields,
)
from baselines.learners.nets import (
    GreedyPolicy,
    build_qnet,
    detached,
    parse_hidden,
)
from baselines.learners.training import ENV_FIELD_HELP
from baselines.scoring.ceiling import nearest_actions
from baselines.scoring.search import HELD_OUT_SEEDS, TRAIN_SEEDS

if TYPE_CHECKING:
    from baselines.learners import Learner

FORMAT = "segswarm-imitation-v1"


@dataclass(frozen=True)
class ImitationConfig:
    """One imitation run: where, how many labelled steps, the network and its fit."""

    setup: str = field_("10x3", "ROBOTSxGROUPS of the training world")
    seed: int = field_(0, "seeds torch and the training episodes")
    task: str = field_("", "the suite task trained in (its training split)")
    env: dict[str, Any] = dataclasses.field(
        default_factory=dict, metadata={"help": ENV_FIELD_HELP}
    )
    sensing: str = field_("local", "sensing while training: local or global")
    observation: str = field_("", "observation ('': the task's)")
    total_frames: int = field_(100_000, "labelled seat steps over all rounds")
    rounds: int = field_(4, "DAgger rounds (round 0: the expert drives)")
    hidden: str = field_("64,64", "hidden layer sizes")
    obs_transform: str = field_("symlog", "network input: symlog or none")
    epochs: int = field_(10, "passes over the data per fit")
    batch_size: int = field_(256, "minibatch size")
    lr: float = field_(1e-3, "Adam learning rate")
    out: str = field_("", "unused (no files): the study saves the checkpoint")
    progress: bool = field_(False, "a line per round")
    tensorboard: bool = field_(False, "unused")

    def __post_init__(self) -> None:
        """Validate early, naming the field."""
        for name in ("total_frames", "rounds", "epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1: got {getattr(self, name)}")
        if self.total_frames < self.rounds:
            raise ValueError("total_frames must be >= rounds (a step per round)")
        parse_hidden(self.hidden)


def _env(cfg: ImitationConfig) -> segswarm.SegregationEnv:
    observation = resolve_observation(cfg.task, cfg.env, cfg.observation)
    fields = world_fields(
        cfg.task, cfg.env, sensing=cfg.sensing, observation=observation
    )
    return segswarm.parallel_env(**{**Setup.parse(cfg.setup).env_fields(), **fields})


def _collect(
    env: segswarm.SegregationEnv,
    steps: int,
    seeds: np.random.Generator,
    net: nn.Module | None,
) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` (observation, expert action) pairs; ``net`` drives (or the expert)."""
    obs_out: list[np.ndarray] = []
    act_out: list[np.ndarray] = []
    got = 0
    while got < steps:
        env.reset(seed=int(seeds.integers(TRAIN_SEEDS, HELD_OUT_SEEDS)))
        ep = env.episode
        while not ep.over and got < steps:
            learners = np.flatnonzero(ep.active)
            scripted = ep.scripted_velocities()
            expert = nearest_actions(
                ep, learners, scripted[ep.learner_robots[learners]]
            )
            obs = ep.observe(learners)
            obs_out.append(np.asarray(obs, dtype=np.float32))
            act_out.append(expert)
            if net is None:
                act = expert
            else:
                with torch.no_grad():
                    q = net(torch.as_tensor(obs, dtype=torch.float32))
                act = q.argmax(dim=1).numpy().astype(np.intp)
            ep.step(scripted, learners, act)
            got += len(learners)
    return np.concatenate(obs_out), np.concatenate(act_out)


def _fit(
    net: nn.Module, obs: np.ndarray, act: np.ndarray, cfg: ImitationConfig
) -> float:
    """Cross-entropy fit on all pairs; the last epoch's training accuracy."""
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    x = torch.as_tensor(obs, dtype=torch.float32)
    y = torch.as_tensor(act, dtype=torch.int64)
    loss_fn = nn.CrossEntropyLoss()
    correct = 0
    for _ in range(cfg.epochs):
        order = torch.randperm(len(x))
        correct = 0
        for start in range(0, len(x), cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            logits = net(x[idx])
            loss = loss_fn(logits, y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            correct += int((logits.argmax(dim=1) == y[idx]).sum())
    return correct / max(len(x), 1)


def train(cfg: ImitationConfig) -> dict[str, Any]:
    """DAgger: the expert's round, then rounds the classifier drives; refit each."""
    t0 = time.perf_counter()
    torch.manual_seed(cfg.seed)
    seeds = np.random.default_rng(cfg.seed)
    env = _env(cfg)
    try:
        obs_size, n_actions = env.config.obs_size, env.config.n_actions
        net = build_qnet(
            obs_size, n_actions, parse_hidden(cfg.hidden), cfg.obs_transform
        )
        per_round = [cfg.total_frames // cfg.rounds] * cfg.rounds
        per_round[0] += cfg.total_frames - sum(per_round)
        data_obs: list[np.ndarray] = []
        data_act: list[np.ndarray] = []
        history = []
        for r, steps in enumerate(per_round):
            o, a = _collect(env, steps, seeds, None if r == 0 else net)
            data_obs.append(o)
            data_act.append(a)
            accuracy = _fit(
                net, np.concatenate(data_obs), np.concatenate(data_act), cfg
            )
            history.append(
                {
                    "round": r,
                    "pairs": int(sum(map(len, data_obs))),
                    "accuracy": accuracy,
                }
            )
            if cfg.progress:
                print(
                    f"round {r}: {history[-1]['pairs']} pairs, accuracy {accuracy:.3f}"
                )
        observation = env.config.observation
    finally:
        env.close()
    frames = int(sum(map(len, data_obs)))
    seconds = time.perf_counter() - t0
    return {
        "format": FORMAT,
        "config": {**dataclasses.asdict(cfg), "observation": observation},
        "state_dict": detached(net),
        "obs_size": obs_size,
        "n_actions": n_actions,
        "history": history,
        "frames": frames,
        "train_seconds": seconds,
        "fps": frames / max(seconds, 1e-9),
        "explored_states": None,
    }


def trained_policy(learner: Learner, ckpt: dict[str, Any], seed: int) -> GreedyPolicy:
    """The classifier, acting on its most likely action (``seed`` is not used)."""
    cfg = ckpt["config"]
    net = build_qnet(
        int(ckpt["obs_size"]),
        int(ckpt["n_actions"]),
        parse_hidden(cfg["hidden"]),
        cfg["obs_transform"],
    )
    net.load_state_dict(ckpt["state_dict"])
    net.eval()
    return GreedyPolicy(net, cfg["observation"])


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> ImitationConfig:
    """One run on setup ``where`` with ``overrides`` over the defaults."""
    return ImitationConfig(**{**overrides, "setup": where, "seed": seed})


CONFIG = ImitationConfig


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: one imitation run, printed."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    add_dataclass_args(parser, ImitationConfig)
    cfg = dataclass_from_args(ImitationConfig, parser.parse_args(argv))
    ckpt = train(dataclasses.replace(cfg, progress=True))
    print(f"{ckpt['frames']} labelled steps in {ckpt['train_seconds']:.0f} s")
    return 0
