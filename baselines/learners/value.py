"""IQL, VDN and QMIX for k learners of segswarm (torchrl modules, our masks).

Every learner reads its own observation (the paper's 2q sector counts) and all
share one Q-network (parameter sharing: the learners are interchangeable robots).
``--algo`` picks how their values are trained:

* ``iql``: independent Double DQN - each learner's own TD target (Tan 1993,
  van Hasselt et al. 2016).
* ``vdn``: the team's Q is the sum of the learners' chosen-action values,
  trained on the sum of their rewards (Sunehag et al. 2018; torchrl's
  ``VDNMixer``).
* ``qmix``: a monotonic mixing network conditioned on the global ``state()``
  (Rashid et al. 2018; torchrl's ``QMixer``).

Learners finish at different steps. A learner that has finished contributes no
transition (IQL) or a zero value (VDN, QMIX) from then on, and no target
bootstraps past its end (:func:`baselines.teams.q_targets`).

Experience comes from ``--worlds`` team worlds stepped together by torchrl's
``Collector`` (:class:`baselines.learners.torchrl_env.TeamTorchEnv`); as in
:mod:`baselines.learners.ddqn`, learning is counted per frame (one world step):
``--updates-per-frame`` gradient steps per frame, fractions carried over, each
batch's minibatches drawn in one call, epsilon annealed over frames.

The script follows :mod:`baselines.learners.ddqn`: seed -> env -> model -> exploration
-> collector -> replay buffer -> loss -> target updates -> optimiser -> logger ->
loop -> deterministic eval -> checkpoint. ``python -m baselines.learners.value --help``
lists every option, e.g.::

    python -m baselines.learners.value --algo qmix --team 5x2/k2 --total-frames 40000
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.modules import QMixer, QValueActor, VDNMixer

from baselines.common import (
    ForwardClock,
    MetricLogger,
    check_at_least_one,
    check_choices,
    check_interval,
    field_,
    seed_everything,
)
from baselines.learners.nets import (
    SymLog,
    build_qnet,
    detached,
    parse_hidden,
)
from baselines.learners.training import (
    ENV_FIELD_HELP,
    EpsilonSchedule,
    WorldConfig,
    common_field,
    finish_team_run,
    run_stages,
    team_checkpoint,
    team_env,
    team_main,
    team_run_fields,
    trained_team_policy,
    whole_batches,
)
from baselines.progress import TrainingProgress
from baselines.scoring.outcomes import outcome_rates
from baselines.teams import (
    Team,
    finished_episodes,
    q_targets,
    team_transitions,
)

if TYPE_CHECKING:
    from baselines.learners import Learner

ALGOS = ("iql", "vdn", "qmix")
# Team worlds per collector batch by default (collection per CPU-second levels
# off from about 16 worlds on: docs/performance.md, "Training").
WORLDS = 32


@dataclass
class MARLValueConfig(WorldConfig):
    """Every hyper-parameter of an IQL / VDN / QMIX run (each one a ``--option``)."""

    algo: str = field_("iql", "iql, vdn or qmix")
    team: str = field_("5x2/k2/one-per-group", "SETUP/kLEARNERS/PLACEMENT")
    task: str = common_field("task")
    env: dict[str, Any] = dataclasses.field(
        default_factory=dict, metadata={"help": ENV_FIELD_HELP}
    )
    sensing: str = common_field("sensing")
    observation: str = common_field("observation")
    seed: int = common_field("seed")
    total_frames: int = field_(40_000, "environment steps to train for")
    init_random_frames: int = field_(
        2_000, "uniformly random steps first (rounded up to whole batches)"
    )
    worlds: int = field_(WORLDS, "team worlds stepped together by the collector")
    frames_per_batch: int = field_(
        100, "env steps per collector batch (rounded up to a multiple of worlds)"
    )
    updates_per_frame: float = field_(
        0.25, "gradient steps per env step (fractions carry to the next batch)"
    )
    batch_size: int = field_(128, "team transitions per gradient step")
    buffer_size: int = field_(100_000, "replay buffer capacity (uniform)")
    lr: float = field_(1e-3, "Adam learning rate")
    fused_adam: bool = field_(True, "Adam's fused kernel (one call for all weights)")
    max_grad_norm: float = field_(10.0, "gradient norm clip")
    gamma: float = field_(0.99, "discount")
    hard_update_interval: int = field_(500, "gradient steps between target copies")
    eps_start: float = field_(1.0, "initial exploration epsilon")
    eps_end: float = field_(0.05, "final exploration epsilon")
    eps_fraction: float = field_(0.4, "fraction of total_frames to anneal epsilon")
    hidden: str = field_("64,64", "hidden layer sizes of the Q-network, commas")
    obs_transform: str = common_field("obs_transform")
    mixing_embed_dim: int = field_(32, "QMIX mixing network width")
    mixer_state: str = field_(
        "state", "QMIX mixer input: state, or state+active (learners' active flags)"
    )
    eval_episodes: int = field_(10, "deterministic episodes at the end (0: none)")
    torch_threads: int = common_field("torch_threads")
    out: str = common_field("out")
    progress: bool = common_field("progress")
    tensorboard: bool = common_field("tensorboard")

    def __post_init__(self) -> None:
        """Validate once, naming the field; an empty observation becomes the world's."""
        self.take_world_observation()
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {ALGOS}: {self.algo!r}")
        Team.parse(self.team)
        check_choices(
            self,
            {
                "sensing": ("local", "global"),
                "obs_transform": ("symlog", "none"),
                "mixer_state": ("state", "state+active"),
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
                "hard_update_interval",
                "mixing_embed_dim",
            ),
        )
        EpsilonSchedule.check(self.eps_start, self.eps_end)
        check_interval(self, "updates_per_frame", 0, 64)
        check_interval(self, "eps_fraction", 0, 1, "(]")
        check_interval(self, "gamma", 0, 1, "(]")
        self.check_network_and_world()


class _StateMixer(nn.Module):
    """QMIX on SymLog(state): positions and velocities on one scale."""

    def __init__(self, state_dim: int, n_agents: int, embed: int) -> None:
        super().__init__()
        self.squash = SymLog()
        self.qmix = QMixer(
            state_shape=(state_dim,),
            mixing_embed_dim=embed,
            n_agents=n_agents,
            device="cpu",
        )

    def forward(self, values: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, k) chosen values, (B, S) states -> (B,) team values."""
        return self.qmix(values.unsqueeze(-1), self.squash(state)).squeeze(-1)


class _SumMixer(nn.Module):
    """VDN through torchrl's ``VDNMixer``."""

    def __init__(self, n_agents: int) -> None:
        super().__init__()
        self.vdn = VDNMixer(n_agents=n_agents, device="cpu")

    def forward(self, values: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, k) chosen values -> (B,) their sum (``state`` is unused)."""
        return self.vdn(values.unsqueeze(-1)).squeeze(-1)


def td_loss(
    sample: Any,
    qnet: nn.Module,
    target_qnet: nn.Module,
    mixer: nn.Module | None,
    target_mixer: nn.Module | None,
    gamma: float,
    with_active: bool = False,
) -> torch.Tensor:
    """The masked Double-DQN TD loss of a batch of team transitions.

    ``with_active`` appends each learner's flag to the mixer's state: whether it
    acts (online side) or goes on (target side).
    """
    obs, act, active = sample["observation"], sample["action"], sample["active"]
    nxt = sample["next"]
    q_all = qnet(obs)  # (B, k, A)
    q_taken = q_all.gather(-1, act.unsqueeze(-1)).squeeze(-1)  # (B, k)
    with torch.no_grad():
        greedy = qnet(nxt["observation"]).argmax(-1, keepdim=True)
        next_value = target_qnet(nxt["observation"]).gather(-1, greedy).squeeze(-1)
        mix_fn = None
        if target_mixer is not None:
            state = nxt["state"]
            if with_active:
                go_on = active & ~nxt["terminated"]
                state = torch.cat([state, go_on.to(state.dtype)], dim=-1)

            def mix_fn(values: torch.Tensor) -> torch.Tensor:
                return target_mixer(values, state)

        target = q_targets(
            nxt["reward"], nxt["terminated"], active, next_value, gamma, mixer=mix_fn
        )
    if mixer is None:
        err = nn.functional.smooth_l1_loss(q_taken, target, reduction="none")
        w = active.to(err.dtype)
        return (err * w).sum() / w.sum().clamp_min(1.0)
    state_now = sample["state"]
    if with_active:
        state_now = torch.cat([state_now, active.to(state_now.dtype)], dim=-1)
    team_q = mixer(q_taken * active.to(q_taken.dtype), state_now)
    return nn.functional.smooth_l1_loss(team_q, target)


def train(cfg: MARLValueConfig) -> dict[str, Any]:
    """Train one team; return its checkpoint.

    :func:`baselines.learners.nets.team_policy_from_checkpoint` turns it into the
    decentralised team policy.
    """
    t_start = time.perf_counter()
    # Seed.
    seed_everything(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    team = Team.parse(cfg.team)

    # Env: B team worlds.
    env_fields = cfg.env_fields()
    env, obs_size, n_actions, state_dim = team_env(cfg, team, env_fields)
    k = env.k
    frames_per_batch, total_frames, random_frames = whole_batches(
        cfg.worlds, cfg.frames_per_batch, cfg.total_frames, cfg.init_random_frames
    )

    # Model (one Q-network shared by every learner) and mixer.
    qnet = build_qnet(obs_size, n_actions, parse_hidden(cfg.hidden), cfg.obs_transform)
    mixer: nn.Module | None = None
    if cfg.algo == "vdn":
        mixer = _SumMixer(k)
    elif cfg.algo == "qmix":
        extra = k if cfg.mixer_state == "state+active" else 0
        mixer = _StateMixer(state_dim + extra, k, cfg.mixing_embed_dim)
    target_qnet = copy.deepcopy(qnet).requires_grad_(False)
    target_mixer = (
        copy.deepcopy(mixer).requires_grad_(False) if mixer is not None else None
    )
    params = list(qnet.parameters()) + (list(mixer.parameters()) if mixer else [])

    # Exploration: epsilon-greedy per learner, set once per batch, linear in
    # frames.
    epsilon = EpsilonSchedule(
        cfg.eps_start, cfg.eps_end, cfg.eps_fraction, cfg.total_frames
    )
    spec = env.full_action_spec_unbatched
    actor = QValueActor(
        qnet,
        in_keys=[("learner", "observation")],
        spec=spec,
        action_key=("learner", "action"),
        action_value_key=("learner", "action_value"),
        chosen_action_value_key=("learner", "chosen_action_value"),
    )
    greedy = epsilon.module(spec, action_key=("learner", "action"))

    explorer = TensorDictSequential(actor, greedy)
    policy_clock = ForwardClock(explorer)

    # Collector.
    collector = Collector(
        env,
        explorer,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        init_random_frames=random_frames,
        auto_register_policy_transforms=False,
        track_traj_ids=False,
    )

    # Replay buffer of team transitions (uniform).
    buffer = ReplayBuffer(storage=LazyTensorStorage(cfg.buffer_size))

    # Optimiser and logger.
    optim = torch.optim.Adam(params, lr=cfg.lr, fused=cfg.fused_adam)
    logger = MetricLogger(cfg.out or None, tensorboard=cfg.tensorboard)

    # Training loop.
    ratio = Fraction(str(cfg.updates_per_frame))
    frames, updates, learning_frames, episodes = 0, 0, 0, 0
    clock = dict.fromkeys(("collect", "replay", "update"), 0.0)
    outcomes: list[list[int]] = []
    returns: list[list[float]] = []
    pbar = TrainingProgress(
        total_frames, f"{cfg.algo} {team.label} seed {cfg.seed}", enabled=cfg.progress
    )
    t_collect = time.perf_counter()
    setup_s, env_setup_s = t_collect - t_start, env.env_seconds
    for data in collector:
        collect_s = time.perf_counter() - t_collect
        clock["collect"] += collect_s
        rows = team_transitions(data)
        n = rows.numel()
        frames += n
        pbar.update(n)
        t0 = time.perf_counter()
        buffer.extend(rows[rows["active"].any(-1)])
        clock["replay"] += time.perf_counter() - t0
        new_outcomes, new_returns = finished_episodes(rows)
        outcomes += new_outcomes
        returns += new_returns
        episodes += len(new_outcomes)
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
            qnet.train()
            for sample in minibatches:
                loss = td_loss(
                    sample,
                    qnet,
                    target_qnet,
                    mixer,
                    target_mixer,
                    cfg.gamma,
                    with_active=cfg.mixer_state == "state+active",
                )
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                optim.step()
                updates += 1
                losses.append(loss.detach())
                if updates % cfg.hard_update_interval == 0:
                    target_qnet.load_state_dict(qnet.state_dict())
                    if mixer is not None and target_mixer is not None:
                        target_mixer.load_state_dict(mixer.state_dict())
            clock["replay"] += t1 - t0
            clock["update"] += time.perf_counter() - t1
        metrics = {
            "train/epsilon": epsilon(frames),
            "time/collect_fps": n / max(collect_s, 1e-9),
        }
        if losses:
            metrics["train/loss"] = float(torch.stack(losses).mean())
        if len(outcomes) >= 10:
            rates = outcome_rates(np.asarray(outcomes))
            metrics.update({f"train/{k}": v for k, v in rates.items()})
            metrics["train/episode_reward"] = float(np.mean(returns))
            pbar.note(succ=metrics["train/success_rate"], eps=epsilon(frames))
            outcomes, returns = [], []
        metrics["time/fps"] = frames / (time.perf_counter() - t_start)
        logger.log(metrics, frames)
        t_collect = time.perf_counter()
    pbar.close()
    collector.shutdown()
    env.close()
    train_seconds, stages = run_stages(
        t_start, setup_s, env.env_seconds - env_setup_s, policy_clock.seconds, clock
    )

    ckpt = team_checkpoint(
        cfg,
        eval_mode="greedy",
        obs_size=obs_size,
        n_actions=n_actions,
        nets={
            "state_dict": detached(qnet),
            "mixer_state_dict": detached(mixer) if mixer else {},
        },
        frames=frames,
        updates=updates,
        episodes=episodes,
        train_seconds=train_seconds,
        stages=stages,
    )
    return finish_team_run(ckpt, cfg, team, env_fields, logger)


# --- the registry's interface (baselines.learners) -----------------------------


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> MARLValueConfig:
    """The config of one run: team ``where``, or setup ``where`` for one seat."""
    return MARLValueConfig(**{**overrides, **team_run_fields(learner, seed, where)})


#: The tested team policy: greedy in the Q-values (:func:`trained_team_policy`).
trained_policy = trained_team_policy


CONFIG = MARLValueConfig


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: train one team, print its final evaluation."""
    description = "IQL / VDN / QMIX for segswarm teams."
    return team_main(MARLValueConfig, train, description, argv)


if __name__ == "__main__":
    raise SystemExit(main())
