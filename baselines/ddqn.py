"""Double DQN for one learning robot of segswarm (torchrl).

The learner is dropped into a random group of a scripted swarm (the Gymnasium
single-learner view, wrapped by ``torchrl.envs.GymWrapper``) and learns from the
paper's observation (2q signed sector counts) which of the q + 1 actions keeps
it with its group on the way to the goal (paper §3-§4: Double DQN, van Hasselt
et al. 2016).

The script follows torchrl's sota DQN layout: seed -> env factories -> model ->
exploration -> collector -> replay buffer -> loss -> target updater ->
optimiser -> logger -> training loop -> deterministic eval -> checkpoint.

Run ``python -m baselines.ddqn --help`` for every hyper-parameter, e.g.::

    python -m baselines.ddqn --setup 5x2 --total-frames 60000 --out runs/5x2

The checkpoint is a plain dict of tensors and primitives: it loads with
``torch.load(path, weights_only=True)``; :func:`baselines.nets.load_policy`
turns it into an ``obs -> action`` callable.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate
from tqdm import tqdm

from baselines.common import (
    DistinctCounter,
    MetricLogger,
    Setup,
    add_dataclass_args,
    dataclass_from_args,
    field_,
    make_torchrl_env,
    outcome_rates,
    seed_everything,
    world_fields,
)
from baselines.evaluate import evaluate, summarise
from baselines.nets import (
    DDQN_FORMAT,
    GreedyPolicy,
    build_qnet,
    detached,
    parse_hidden,
    save_checkpoint,
)


@dataclass
class DDQNConfig:
    """Every hyper-parameter of a Double DQN run (each one a ``--option``)."""

    setup: str = field_("5x1", "training setup ROBOTSxGROUPS (robots per group)")
    task: str = field_("", "task of segswarm.tasks ('': the default world)")
    env: dict[str, Any] = dataclasses.field(
        default_factory=dict,
        metadata={"help": "more env config fields (JSON), over task and options"},
    )
    sensing: str = field_("local", "sensing while training: local or global")
    observation: str = field_("paper", "observation: paper or paper+goal")
    seed: int = field_(0, "seeds torch, numpy, random and the env")
    total_frames: int = field_(60_000, "environment steps to train for")
    init_random_frames: int = field_(2_000, "uniformly random steps first")
    frames_per_batch: int = field_(100, "env steps per collector batch")
    updates_per_batch: int = field_(25, "gradient steps after each batch")
    batch_size: int = field_(128, "transitions per gradient step")
    buffer_size: int = field_(100_000, "replay buffer capacity (uniform)")
    lr: float = field_(1e-3, "Adam learning rate")
    max_grad_norm: float = field_(10.0, "gradient norm clip")
    gamma: float = field_(0.99, "discount")
    loss_function: str = field_("smooth_l1", "TD loss: l2, l1 or smooth_l1")
    target_update: str = field_("hard", "target network update: hard or soft")
    hard_update_interval: int = field_(500, "gradient steps between hard copies")
    soft_update_tau: float = field_(0.005, "soft update rate (1 - eps of torchrl)")
    eps_start: float = field_(1.0, "initial exploration epsilon")
    eps_end: float = field_(0.05, "final exploration epsilon")
    eps_fraction: float = field_(0.4, "fraction of total_frames to anneal epsilon")
    hidden: str = field_("64,64", "hidden layer sizes of the Q-network, commas")
    obs_transform: str = field_("symlog", "network input: symlog or none")
    eval_every: int = field_(20_000, "frames between deterministic evaluations")
    eval_episodes: int = field_(10, "episodes per evaluation (0: none)")
    explored_cap: int = field_(2_000_000, "memory cap of the explored-state set")
    torch_threads: int = field_(1, "torch intra-op threads (the env is serial)")
    out: str = field_("", "output folder: metrics.csv, checkpoint.pt (''=none)")
    progress: bool = field_(True, "show a tqdm progress bar")
    tensorboard: bool = field_(True, "also log to TensorBoard if it is installed")

    def __post_init__(self) -> None:
        """Validate the choices and ranges once, naming the field."""
        Setup.parse(self.setup)
        choices = {
            "sensing": ("local", "global"),
            "observation": ("paper", "paper+goal"),
            "loss_function": ("l2", "l1", "smooth_l1"),
            "target_update": ("hard", "soft"),
            "obs_transform": ("symlog", "none"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(
                    f"{name} must be one of {allowed}: {getattr(self, name)!r}"
                )
        for name in ("total_frames", "frames_per_batch", "batch_size", "buffer_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1: got {getattr(self, name)}")
        if not 0.0 <= self.eps_end <= self.eps_start <= 1.0:
            raise ValueError("need 0 <= eps_end <= eps_start <= 1")
        parse_hidden(self.hidden)
        self.env_fields()

    def env_fields(self) -> dict[str, Any]:
        """The world's env fields (all but the size): task, options, ``env``."""
        return world_fields(
            self.task, self.env, sensing=self.sensing, observation=self.observation
        )


# -- training ------------------------------------------------------------------


def train(cfg: DDQNConfig) -> dict[str, Any]:
    """Train one learner; return the checkpoint dict (see :func:`save_checkpoint`).

    Args:
        cfg: The run's config.

    Returns:
        The checkpoint: ``state_dict``, ``config`` (primitives), and the run's
        ``explored_states``, ``frames``, ``train_seconds``, ``fps``.
    """
    t_start = time.perf_counter()
    # Seed.
    seed_everything(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    setup = Setup.parse(cfg.setup)

    # Env factories.
    env_fields = cfg.env_fields()
    train_env = make_torchrl_env(setup, info_keys=("outcome",), **env_fields)
    train_env.set_seed(cfg.seed)
    obs_size = int(train_env.observation_spec["observation"].shape[-1])
    action_spec = train_env.action_spec
    n_actions = int(action_spec.shape[-1])

    # Model.
    qnet = build_qnet(obs_size, n_actions, parse_hidden(cfg.hidden), cfg.obs_transform)
    actor = QValueActor(qnet, in_keys=["observation"], spec=action_spec)

    # Exploration.
    anneal = max(1, int(cfg.eps_fraction * cfg.total_frames))
    greedy = EGreedyModule(
        action_spec,
        eps_init=cfg.eps_start,
        eps_end=cfg.eps_end,
        annealing_num_steps=anneal,
    )
    explorer = TensorDictSequential(actor, greedy)

    # Collector.
    collector = Collector(
        train_env,
        explorer,
        frames_per_batch=cfg.frames_per_batch,
        total_frames=cfg.total_frames,
        init_random_frames=cfg.init_random_frames,
        auto_register_policy_transforms=False,
    )

    # Replay buffer (uniform: torchrl's prioritised sampler needs its compiled
    # extension).
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(cfg.buffer_size), batch_size=cfg.batch_size
    )

    # Loss.
    loss_module = DQNLoss(
        actor,
        loss_function=cfg.loss_function,
        double_dqn=True,
        delay_value=True,
        action_space=action_spec,
    )
    loss_module.make_value_estimator(gamma=cfg.gamma)

    # Target updater.
    updater: HardUpdate | SoftUpdate
    if cfg.target_update == "hard":
        updater = HardUpdate(
            loss_module, value_network_update_interval=cfg.hard_update_interval
        )
    elif cfg.target_update == "soft":
        updater = SoftUpdate(loss_module, eps=1.0 - cfg.soft_update_tau)
    else:
        raise ValueError(f"target_update must be hard or soft: {cfg.target_update!r}")

    # Optimiser.
    optim = torch.optim.Adam(loss_module.parameters(), lr=cfg.lr)

    # Logger.
    logger = MetricLogger(cfg.out or None, tensorboard=cfg.tensorboard)

    # Training loop.
    explored = DistinctCounter(cfg.explored_cap)
    frames, updates, next_eval = 0, 0, cfg.eval_every
    sample_s = update_s = 0.0
    outcomes: list[int] = []
    returns: list[float] = []
    pbar = tqdm(total=cfg.total_frames, disable=not cfg.progress, desc=setup.name)
    t_collect = time.perf_counter()
    for data in collector:
        collect_s = time.perf_counter() - t_collect
        data = data.reshape(-1)
        n = data.numel()
        frames += n
        pbar.update(n)
        buffer.extend(data)
        explored.update(data["observation"].numpy())
        done = data["next", "done"].squeeze(-1)
        outcomes += data["next", "outcome"][done].long().tolist()
        returns += data["next", "episode_reward"][done].squeeze(-1).tolist()
        greedy.step(n)
        losses = []
        t0 = time.perf_counter()
        if frames >= cfg.init_random_frames:
            for _ in range(cfg.updates_per_batch):
                ts = time.perf_counter()
                sample = buffer.sample()
                sample_s += time.perf_counter() - ts
                loss = loss_module(sample)["loss"]
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(loss_module.parameters(), cfg.max_grad_norm)
                optim.step()
                updater.step()
                updates += 1
                losses.append(loss.detach())
        update_s += time.perf_counter() - t0
        metrics = {
            "train/epsilon": float(greedy.eps),
            "train/explored_states": float(len(explored)),
            "time/collect_fps": n / max(collect_s, 1e-9),
        }
        if losses:
            metrics["train/loss"] = float(torch.stack(losses).mean())
        if len(outcomes) >= 20:
            rates = outcome_rates(outcomes)
            metrics.update({f"train/{k}": v for k, v in rates.items()})
            metrics["train/episode_reward"] = float(np.mean(returns))
            pbar.set_postfix(
                succ=f"{metrics['train/success_rate']:.2f}",
                eps=f"{greedy.eps:.2f}",
            )
            outcomes, returns = [], []
        metrics["time/fps"] = frames / (time.perf_counter() - t_start)
        if cfg.eval_episodes and frames >= next_eval:
            next_eval += cfg.eval_every
            metrics.update(_eval_metrics(qnet, cfg, setup, frames))
        logger.log(metrics, frames)
        t_collect = time.perf_counter()
    pbar.close()
    collector.shutdown()
    train_env.close()
    train_seconds = time.perf_counter() - t_start

    # Deterministic eval.
    final: dict[str, float] = {}
    if cfg.eval_episodes:
        final = _eval_metrics(qnet, cfg, setup, frames)
    logger.log(
        {
            **final,
            "time/train_seconds": train_seconds,
            "time/update_seconds": update_s,
            "time/sample_seconds": sample_s,
            "time/fps": frames / train_seconds,
        },
        frames,
    )
    logger.close()

    # Checkpoint.
    ckpt = {
        "format": DDQN_FORMAT,
        "config": dataclasses.asdict(cfg),
        "obs_size": obs_size,
        "n_actions": n_actions,
        "state_dict": detached(qnet),
        "explored_states": len(explored),
        "explored_capped": explored.capped,
        "frames": frames,
        "updates": updates,
        "train_seconds": train_seconds,
        "update_seconds": update_s,
        "fps": frames / train_seconds,
        "torch_version": str(torch.__version__),
    }
    if cfg.out:
        save_checkpoint(ckpt, Path(cfg.out) / "checkpoint.pt")
    return ckpt


def _eval_metrics(
    qnet: nn.Module, cfg: DDQNConfig, setup: Setup, frames: int
) -> dict[str, float]:
    policy = GreedyPolicy(qnet, cfg.observation)
    records = evaluate(
        policy,
        setup,
        cfg.eval_episodes,
        seed=10_000_000 + cfg.seed,  # kept apart from the experiment's test seeds
        **cfg.env_fields(),
    )
    s = summarise(records)
    return {
        "eval/success_rate": s["success_rate"],
        "eval/episode_reward": s["mean_ret"],
        "eval/steps": s["mean_steps"],
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: train one learner, print its final evaluation."""
    parser = argparse.ArgumentParser(
        description="Double DQN (torchrl) for one segswarm learner."
    )
    add_dataclass_args(parser, DDQNConfig)
    cfg = dataclass_from_args(DDQNConfig, parser.parse_args(argv))
    ckpt = train(cfg)
    print(
        f"trained {cfg.setup}: {ckpt['frames']} frames in "
        f"{ckpt['train_seconds']:.0f} s ({ckpt['fps']:.0f} frames/s), "
        f"{ckpt['explored_states']} explored states"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
