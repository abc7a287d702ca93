"""Double DQN for one learning robot of segswarm (torchrl).

The learner is dropped into a random group of a scripted swarm and learns from
the paper's observation (2q signed sector counts) which of the q + 1 actions
keeps it with its group on the way to the goal (paper §3-§4: Double DQN, van
Hasselt et al. 2016).

Experience comes from ``--worlds`` B independent worlds stepped together
(:class:`baselines.learners.torchrl_env.SegregationTorchEnv`, one learner each): the
collector evaluates the policy once per step of all B worlds, so torchrl's
fixed cost per env step is shared by B frames. Learning is counted per frame
(one learner step) whatever B: ``--updates-per-frame`` gradient steps per frame
(fractions carry over, so the ratio is exact over a run) and epsilon annealed
over the same frames; each batch's minibatches are drawn from the buffer in one
call. ``--worlds 1`` is the one-env schedule of earlier versions.

The script follows torchrl's sota DQN layout: seed -> env factories -> model ->
exploration -> collector -> replay buffer -> loss -> target updater ->
optimiser -> logger -> training loop -> deterministic eval -> checkpoint.

Run ``python -m baselines.learners.ddqn --help`` for every hyper-parameter, e.g.::

    python -m baselines.learners.ddqn --setup 5x2 --total-frames 60000 --out runs/5x2

The checkpoint is a plain dict of tensors and primitives: it loads with
``torch.load(path, weights_only=True)``; :func:`baselines.learners.nets.load_policy`
turns it into an ``obs -> action`` callable.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.modules import QValueActor
from torchrl.objectives import HardUpdate, SoftUpdate

from baselines.common import (
    DistinctCounter,
    ForwardClock,
    MetricLogger,
    Setup,
    add_dataclass_args,
    check_at_least_one,
    check_choices,
    check_interval,
    dataclass_from_args,
    field_,
    seed_everything,
)
from baselines.learners.ddqn_loss import DoubleDQNLoss, loss_tensors
from baselines.learners.nets import (
    DDQN_FORMAT,
    EpsilonGreedyPolicy,
    GreedyPolicy,
    build_qnet,
    detached,
    parse_hidden,
    policy_from_checkpoint,
    save_checkpoint,
)
from baselines.learners.torchrl_env import SegregationTorchEnv
from baselines.learners.training import (
    ENV_FIELD_HELP,
    EpsilonSchedule,
    WorldConfig,
    common_field,
    log_final,
    machine,
    run_stages,
    whole_batches,
)
from baselines.progress import TrainingProgress
from baselines.scoring.evaluate import evaluate, summarise
from baselines.scoring.outcomes import outcome_rates

if TYPE_CHECKING:
    from baselines.learners import Learner

# Worlds per collector batch by default: collection per CPU-second levels off
# from about 16 worlds on (docs/performance.md, "Training").
WORLDS = 32


@dataclass
class DDQNConfig(WorldConfig):
    """Every hyper-parameter of a Double DQN run (each one a ``--option``)."""

    setup: str = field_("5x1", "training setup ROBOTSxGROUPS (robots per group)")
    task: str = common_field("task")
    env: dict[str, Any] = dataclasses.field(
        default_factory=dict, metadata={"help": ENV_FIELD_HELP}
    )
    sensing: str = common_field("sensing")
    observation: str = common_field("observation")
    seed: int = common_field("seed")
    total_frames: int = field_(60_000, "environment steps to train for")
    init_random_frames: int = field_(
        2_000, "uniformly random steps first (rounded up to whole batches)"
    )
    worlds: int = field_(WORLDS, "worlds stepped together by the collector")
    frames_per_batch: int = field_(
        100, "env steps per collector batch (rounded up to a multiple of worlds)"
    )
    updates_per_frame: float = field_(
        0.25, "gradient steps per env step (fractions carry to the next batch)"
    )
    batch_size: int = field_(128, "transitions per gradient step")
    buffer_size: int = field_(100_000, "replay buffer capacity (uniform)")
    lr: float = field_(1e-3, "Adam learning rate")
    fused_adam: bool = field_(
        True, "Adam's fused kernel (one call for all weights; not with --compile)"
    )
    compile: bool = field_(
        False, "torch.compile the gradient step, Adam included (10-25 s to compile)"
    )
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
    obs_transform: str = common_field("obs_transform")
    eval_every: int = field_(20_000, "frames between deterministic evaluations")
    eval_episodes: int = field_(10, "episodes per evaluation (0: none)")
    keep: str = field_(
        "final",
        "which Q-network the run keeps: final (its last weights) or best (the"
        " weights of its best evaluation - success rate, then return - the final"
        " weights included; needs eval_episodes >= 1)",
    )
    explored_cap: int = field_(2_000_000, "memory cap of the explored-state set")
    torch_threads: int = common_field("torch_threads")
    out: str = common_field("out")
    progress: bool = common_field("progress")
    tensorboard: bool = common_field("tensorboard")

    def __post_init__(self) -> None:
        """Validate once, naming the field; an empty observation becomes the world's."""
        self.take_world_observation()
        Setup.parse(self.setup)
        check_choices(
            self,
            {
                "sensing": ("local", "global"),
                "loss_function": ("l2", "l1", "smooth_l1"),
                "target_update": ("hard", "soft"),
                "obs_transform": ("symlog", "none"),
                "keep": ("final", "best"),
            },
        )
        check_at_least_one(
            self,
            (
                "total_frames",
                "worlds",
                "frames_per_batch",
                "batch_size",
                "buffer_size",
                "eval_every",
            ),
        )
        if self.keep == "best" and self.eval_episodes < 1:
            raise ValueError(
                "keep='best' chooses among the evaluations' weights: it needs "
                f"eval_episodes >= 1 (got eval_episodes={self.eval_episodes})"
            )
        check_interval(self, "updates_per_frame", 0, 64)
        EpsilonSchedule.check(self.eps_start, self.eps_end)
        self.check_network_and_world()


# -- training ------------------------------------------------------------------


def train(cfg: DDQNConfig) -> dict[str, Any]:
    """Train one learner; return the checkpoint dict (see :func:`save_checkpoint`).

    Args:
        cfg: The run's config.

    Returns:
        The checkpoint: ``state_dict``, ``config`` (primitives), and the run's
        ``explored_states``, ``frames``, ``train_seconds``, ``fps`` and
        ``stage_seconds`` (where the wall time went: setup - building,
        first reset -, env, policy, collector - torchrl's plumbing -,
        replay, update, eval, other), ``kept_frames`` and ``kept_eval``: the
        frames the kept weights had trained for (``cfg.keep``) and their
        evaluation (``{}`` without one). ``kept_eval`` is the best of several
        scores on the same evaluation episodes, so it overstates the kept
        weights; only a test on other episodes estimates them.
    """
    t_start = time.perf_counter()
    # Seed.
    seed_everything(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    setup = Setup.parse(cfg.setup)

    # Env factories: B worlds, world b seeded seed * B + b (runs with other
    # seeds never share a world; one world is seeded as a lone env).
    env_fields = cfg.env_fields()
    train_env = SegregationTorchEnv(cfg.worlds, **setup.env_fields(), **env_fields)
    train_env.set_seed(cfg.seed * cfg.worlds)
    obs_size = int(train_env.observation_spec["observation"].shape[-1])
    action_spec = train_env.action_spec_unbatched
    n_actions = int(action_spec.space.n)
    frames_per_batch, total_frames, random_frames = whole_batches(
        cfg.worlds, cfg.frames_per_batch, cfg.total_frames, cfg.init_random_frames
    )

    # Model.
    qnet = build_qnet(obs_size, n_actions, parse_hidden(cfg.hidden), cfg.obs_transform)
    actor = QValueActor(qnet, in_keys=["observation"], spec=action_spec)

    # Exploration: epsilon set once per batch, linear in frames.
    epsilon = EpsilonSchedule(
        cfg.eps_start, cfg.eps_end, cfg.eps_fraction, cfg.total_frames
    )
    greedy = epsilon.module(action_spec)
    explorer = TensorDictSequential(actor, greedy)
    policy_clock = ForwardClock(explorer)

    # Collector.
    collector = Collector(
        train_env,
        explorer,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        init_random_frames=random_frames,
        auto_register_policy_transforms=False,
        track_traj_ids=False,
    )

    # Replay buffer (uniform: torchrl's prioritised sampler needs its compiled
    # extension).
    buffer = ReplayBuffer(storage=LazyTensorStorage(cfg.buffer_size))

    # Loss.
    loss_module = DoubleDQNLoss(actor, qnet, cfg.loss_function, cfg.gamma)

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
    params = list(loss_module.parameters())
    # A compiled step traces Adam's own update into its graph; the fused kernel
    # is opaque to the compiler (a graph break: no faster than eager).
    optim = torch.optim.Adam(
        params, lr=cfg.lr, fused=cfg.fused_adam and not cfg.compile
    )

    def gradient_step(*batch: torch.Tensor) -> torch.Tensor:
        loss = loss_module.loss(*batch)
        loss.backward()
        nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
        optim.step()
        return loss.detach()

    step_fn = torch.compile(gradient_step) if cfg.compile else gradient_step

    # Logger.
    logger = MetricLogger(cfg.out or None, tensorboard=cfg.tensorboard)

    # Training loop.
    explored = DistinctCounter(cfg.explored_cap)
    ratio = Fraction(str(cfg.updates_per_frame))
    frames, updates, learning_frames, next_eval = 0, 0, 0, cfg.eval_every
    clock = dict.fromkeys(("collect", "replay", "update", "eval"), 0.0)
    outcomes: list[int] = []
    returns: list[float] = []
    # keep="best": the best evaluation so far, its weights and frame count.
    best: dict[str, float] | None = None
    best_state: dict[str, torch.Tensor] = {}
    best_frames = 0
    pbar = TrainingProgress(
        total_frames, f"ddqn {setup.label} seed {cfg.seed}", enabled=cfg.progress
    )
    t_collect = time.perf_counter()
    setup_s, env_setup_s = t_collect - t_start, train_env.env_seconds
    for data in collector:
        collect_s = time.perf_counter() - t_collect
        clock["collect"] += collect_s
        data = data.reshape(-1)
        n = data.numel()
        frames += n
        pbar.update(n)
        t0 = time.perf_counter()
        buffer.extend(data)
        clock["replay"] += time.perf_counter() - t0
        explored.update(data["observation"].numpy())
        done = data["next", "done"].squeeze(-1)
        outcomes += data["next", "outcome"][done].tolist()
        returns += data["next", "episode_reward"][done].squeeze(-1).tolist()
        greedy.eps.fill_(epsilon(frames))
        losses = []
        if frames >= random_frames:
            learning_frames += n
            due = math.floor(ratio * learning_frames) - updates
            t0 = time.perf_counter()
            minibatches = (
                buffer.sample(due * cfg.batch_size).split(cfg.batch_size) if due else ()
            )
            t1 = time.perf_counter()
            for sample in minibatches:
                optim.zero_grad(set_to_none=False)
                losses.append(step_fn(*loss_tensors(sample)))
                updater.step()
                updates += 1
            clock["replay"] += t1 - t0
            clock["update"] += time.perf_counter() - t1
        metrics = {
            "train/epsilon": epsilon(frames),
            "train/explored_states": float(len(explored)),
            "time/collect_fps": n / max(collect_s, 1e-9),
        }
        if losses:
            metrics["train/loss"] = float(torch.stack(losses).mean())
        if len(outcomes) >= 20:
            rates = outcome_rates(outcomes)
            metrics.update({f"train/{k}": v for k, v in rates.items()})
            metrics["train/episode_reward"] = float(np.mean(returns))
            pbar.note(succ=metrics["train/success_rate"], eps=epsilon(frames))
            outcomes, returns = [], []
        metrics["time/fps"] = frames / (time.perf_counter() - t_start)
        if cfg.eval_episodes and frames >= next_eval:
            next_eval += cfg.eval_every
            t0 = time.perf_counter()
            scores = _eval_metrics(qnet, cfg, setup, frames)
            metrics.update(scores)
            if cfg.keep == "best" and _better(scores, best):
                best, best_state, best_frames = scores, detached(qnet), frames
            clock["eval"] += time.perf_counter() - t0
        logger.log(metrics, frames)
        t_collect = time.perf_counter()
    pbar.close()
    collector.shutdown()
    train_env.close()
    env_s = train_env.env_seconds - env_setup_s
    train_seconds, stages = run_stages(
        t_start, setup_s, env_s, policy_clock.seconds, clock
    )

    # Deterministic eval of the final weights (the curve's last point), then
    # keep="best" takes an earlier evaluation's weights where they scored
    # strictly better (a tie goes to the final weights; among earlier ones,
    # to the first).
    final: dict[str, float] = {}
    if cfg.eval_episodes:
        final = _eval_metrics(qnet, cfg, setup, frames)
    log_final(logger, final, frames, train_seconds, stages)
    kept, kept_frames = final, frames
    if cfg.keep == "best" and best is not None and _better(best, final):
        qnet.load_state_dict(best_state)
        kept, kept_frames = best, best_frames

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
        # The weights kept (keep): trained for this many frames, and their
        # evaluation (empty without one).
        "kept_frames": kept_frames,
        "kept_eval": kept,
        "updates": updates,
        "train_seconds": train_seconds,
        "update_seconds": stages["update"],
        "stage_seconds": stages,
        "fps": frames / train_seconds,
        "torch_version": str(torch.__version__),
        "machine": machine(),
        "curves": logger.curves,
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


def _better(scores: dict[str, float], than: dict[str, float] | None) -> bool:
    """Whether an evaluation beats another: success rate, then mean return."""
    if than is None:
        return True
    key = ("eval/success_rate", "eval/episode_reward")
    return tuple(scores[k] for k in key) > tuple(than[k] for k in key)


# --- the registry's interface (baselines.learners) -----------------------------


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> DDQNConfig:
    """The config of one run on setup ``where`` (``overrides`` over the defaults)."""
    return DDQNConfig(**{**overrides, "setup": where, "seed": seed, "progress": True})


def trained_policy(learner: Learner, ckpt: dict[str, Any], seed: int) -> GreedyPolicy:
    """The tested policy: greedy in the Q-values (``seed`` is not used)."""
    return policy_from_checkpoint(ckpt)


CONFIG = DDQNConfig
#: Re-tests: epsilon-greedy at the run's final exploration rate.
ACTING = ("epsilon",)


def acting_policy(
    learner: Learner, ckpt: dict[str, Any], mode: str, seed: int
) -> EpsilonGreedyPolicy:
    """The checkpoint acting epsilon-greedily at its final rate (``eps_end``)."""
    eps = float(ckpt["config"]["eps_end"])
    return EpsilonGreedyPolicy(
        policy_from_checkpoint(ckpt), int(ckpt["n_actions"]), eps, seed
    )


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
