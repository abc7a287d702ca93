"""MAPPO and IPPO for k learners of segswarm (discrete actions, shared actor).

Every learner samples its action from one shared categorical policy over the q + 1
actions, reading only its own observation (decentralised execution). ``--algo``
picks the critic used while training:

* ``ippo``: a decentralised critic ``V(o_i)`` (de Witt et al. 2020);
* ``mappo``: a centralised critic ``V(state, o_i)`` on the global ``state()``
  and the learner's own observation (the agent-specific global state of Yu et
  al. 2022).

Learners finish at different steps: each one's advantages (GAE) run only over
the rows where it acted and stop at its own end
(:func:`baselines.teams.masked_gae`); rows where it no longer acts are
masked out of the policy, value and entropy terms.

Each iteration's rollout is ``--frames-per-batch`` world steps from
``--worlds`` team worlds stepped together by torchrl's ``Collector``
(:class:`baselines.learners.torchrl_env.TeamTorchEnv`), the actor sampled once per step
of all worlds; advantages run along each world's own time axis and bootstrap at
the rollout's end, as a one-world rollout does.

The script follows :mod:`baselines.learners.ddqn`'s layout (seed -> env -> model ->
collector -> advantages -> loss -> optimiser -> logger -> loop -> eval ->
checkpoint). ``python -m baselines.learners.ppo --help`` lists every option, e.g.::

    python -m baselines.learners.ppo --algo mappo --team 5x2/k2 --total-frames 60000
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector

from baselines.common import (
    ForwardClock,
    MetricLogger,
    check_at_least_one,
    check_choices,
    check_interval,
    field_,
    seed_everything,
    world_config,
)
from baselines.learners.kickstart import RULES, fit_actor, rule_pairs, task_rule
from baselines.learners.nets import (
    TeamGreedyPolicy,
    build_qnet,
    detached,
    parse_hidden,
    team_policy_from_checkpoint,
)
from baselines.learners.ppo_loss import (
    Critic,
    Sample,
    distill_weight,
    entropy_weight,
    ppo_loss,
)
from baselines.learners.training import (
    ENV_FIELD_HELP,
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
    masked_gae,
    team_transitions,
)

if TYPE_CHECKING:
    from baselines.learners import Learner

ALGOS = ("mappo", "ippo")
# Team worlds per rollout by default: 1,000 frames are ~63 steps of each of 16
# worlds (collection per CPU-second levels off from about 16 worlds on:
# docs/performance.md, "Training").
WORLDS = 16


@dataclass
class MARLPPOConfig(WorldConfig):
    """Every hyper-parameter of a MAPPO / IPPO run (each one a ``--option``)."""

    algo: str = field_("mappo", "mappo (centralised critic) or ippo")
    team: str = field_("5x2/k2/one-per-group", "SETUP/kLEARNERS/PLACEMENT")
    task: str = common_field("task")
    env: dict[str, Any] = dataclasses.field(
        default_factory=dict, metadata={"help": ENV_FIELD_HELP}
    )
    sensing: str = common_field("sensing")
    observation: str = common_field("observation")
    seed: int = common_field("seed")
    total_frames: int = field_(60_000, "environment steps to train for")
    worlds: int = field_(WORLDS, "team worlds stepped together by the collector")
    frames_per_batch: int = field_(
        1_000,
        "env steps per rollout, one PPO iteration (rounded up to a multiple of worlds)",
    )
    epochs: int = field_(4, "passes over each rollout")
    minibatch_size: int = field_(256, "learner-steps per gradient step")
    lr: float = field_(1e-3, "Adam learning rate (actor and critic)")
    fused_adam: bool = field_(True, "Adam's fused kernel (one call for all weights)")
    max_grad_norm: float = field_(1.0, "gradient norm clip")
    gamma: float = field_(0.99, "discount")
    gae_lambda: float = field_(0.95, "GAE lambda")
    clip_epsilon: float = field_(0.2, "PPO ratio clip")
    entropy_coef: float = field_(0.01, "entropy bonus weight")
    entropy_coef_end: float | None = field_(
        None,
        "entropy bonus weight at the last frame, reached linearly from "
        "entropy_coef over training (None: constant entropy_coef)",
    )
    value_coef: float = field_(0.5, "value loss weight")
    hidden: str = field_("64,64", "hidden layer sizes of actor and critic, commas")
    obs_transform: str = common_field("obs_transform")
    kickstart: str = field_(
        "",
        "fit the actor to a rule before learning: '' (no) or prior (the task's "
        "stored searched rule; one learner per world)",
    )
    kickstart_frames: int = field_(
        20_000, "learner steps of the rule the actor is fitted to (in the frames)"
    )
    kickstart_epochs: int = field_(20, "passes over the rule's steps")
    kickstart_lr: float | None = field_(
        None, "Adam learning rate of the actor's fit to the rule (None: lr)"
    )
    kickstart_coef: float = field_(
        0.0,
        "weight of a cross-entropy to the rule's action on PPO's own states, "
        "falling linearly to 0 at the last frame (0: none; needs kickstart)",
    )
    critic_warmup: int = field_(
        0, "frames at the start of PPO during which only the critic learns"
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
                "kickstart": RULES,
            },
        )
        if self.kickstart:
            if not self.task:
                raise ValueError("kickstart: the stored rule is a task's: set task")
            if Team.parse(self.team).learners != 1:
                raise ValueError(
                    f"kickstart: a rule drives one learner per world: team "
                    f"{self.team!r} has more"
                )
            task_rule(self.task, world_config({"task": self.task}))
        if self.kickstart_coef < 0 or (self.kickstart_coef > 0 and not self.kickstart):
            raise ValueError(
                f"kickstart_coef must be >= 0 and needs kickstart: "
                f"{self.kickstart_coef!r} with kickstart={self.kickstart!r}"
            )
        if self.kickstart_lr is not None and not self.kickstart_lr > 0:
            raise ValueError(f"kickstart_lr must be > 0: {self.kickstart_lr!r}")
        if self.critic_warmup < 0:
            raise ValueError(f"critic_warmup must be >= 0: {self.critic_warmup!r}")
        check_at_least_one(
            self,
            (
                "total_frames",
                "worlds",
                "frames_per_batch",
                "epochs",
                "minibatch_size",
                "kickstart_frames",
                "kickstart_epochs",
            ),
        )
        check_interval(self, "gamma", 0, 1)
        check_interval(self, "gae_lambda", 0, 1)
        check_interval(self, "clip_epsilon", 0, 1, "()")
        if self.entropy_coef < 0 or (
            self.entropy_coef_end is not None and self.entropy_coef_end < 0
        ):
            raise ValueError(
                "entropy_coef and entropy_coef_end must be >= 0: "
                f"{self.entropy_coef!r}, {self.entropy_coef_end!r}"
            )
        self.check_network_and_world()


def train(cfg: MARLPPOConfig) -> dict[str, Any]:
    """Train one team; return the checkpoint dict (same format as marl_value's).

    The actor is stored as ``state_dict``, so
    :func:`baselines.learners.nets.team_policy_from_checkpoint` reads it as it reads a
    Q-network.
    """
    t_start = time.perf_counter()
    # Seed.
    seed_everything(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    team = Team.parse(cfg.team)
    gen = torch.Generator().manual_seed(cfg.seed)

    # Env: B team worlds.
    env_fields = cfg.env_fields()
    env, obs_size, n_actions, state_dim = team_env(cfg, team, env_fields)
    # Whole steps of every world per rollout, whole rollouts per run.
    frames_per_batch, total_frames, _ = whole_batches(
        cfg.worlds, cfg.frames_per_batch, cfg.total_frames
    )

    # Model.
    hidden = parse_hidden(cfg.hidden)
    actor = build_qnet(obs_size, n_actions, hidden, cfg.obs_transform)  # logits
    head = actor[-1]
    assert isinstance(head, nn.Linear)
    with torch.no_grad():  # a near-uniform initial policy
        head.weight.mul_(0.01)
        head.bias.zero_()
    kicked: dict[str, Any] = {}
    rule = None
    if cfg.kickstart:  # the rule's steps, then the actor fitted to them
        world = world_config({**team.env_fields(), **env_fields})
        rule = task_rule(cfg.task, world)
        obs, act = rule_pairs(rule, world, cfg.kickstart_frames, cfg.seed)
        agreement = fit_actor(
            actor,
            obs,
            act,
            epochs=cfg.kickstart_epochs,
            batch_size=cfg.minibatch_size,
            lr=cfg.lr if cfg.kickstart_lr is None else cfg.kickstart_lr,
            generator=gen,
        )
        kicked = {
            "kickstart_frames": len(act),
            "kickstart_agreement": agreement,
            "kickstart_rule": [float(x) for x in rule.params],
        }
    critic = Critic(obs_size, state_dim, hidden, central=cfg.algo == "mappo")
    params = list(actor.parameters()) + list(critic.parameters())
    optim = torch.optim.Adam(params, lr=cfg.lr, fused=cfg.fused_adam)
    logger = MetricLogger(cfg.out or None, tensorboard=cfg.tensorboard)

    # Collector: the shared actor samples every learner's action at once.
    sampler = TensorDictModule(
        Sample(actor, gen),
        in_keys=[("learner", "observation")],
        out_keys=[("learner", "action")],
    )
    policy_clock = ForwardClock(sampler)
    collector = Collector(
        env,
        sampler,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        auto_register_policy_transforms=False,
        track_traj_ids=False,
    )

    # Training loop.
    frames, iterations, episodes = 0, 0, 0
    clock = dict.fromkeys(("collect", "advantages", "update"), 0.0)
    pbar = TrainingProgress(
        total_frames, f"{cfg.algo} {team.label} seed {cfg.seed}", enabled=cfg.progress
    )
    t_collect = time.perf_counter()
    setup_s, env_setup_s = t_collect - t_start, env.env_seconds
    for batch in collector:
        collect_s = time.perf_counter() - t_collect
        clock["collect"] += collect_s
        # (worlds, steps) -> (steps, worlds): advantages run along time.
        data = team_transitions(batch.transpose(0, 1)).reshape(batch.shape[1], -1)
        n = data.numel()
        frames += n
        pbar.update(n)
        t0 = time.perf_counter()
        nxt = data["next"]
        with torch.no_grad():
            logp_old = torch.distributions.Categorical(
                logits=actor(data["observation"])
            ).log_prob(data["action"])
            value = critic(data["observation"], data["state"])
            next_value = critic(nxt["observation"], nxt["state"])
        adv, ret = masked_gae(
            nxt["reward"].numpy(),
            value.numpy(),
            next_value.numpy(),
            nxt["terminated"].numpy(),
            data["active"].numpy(),
            nxt["active"].numpy(),
            cfg.gamma,
            cfg.gae_lambda,
        )
        mask = data["active"]
        obs = data["observation"]
        critic_in = obs
        if critic.central:
            s = (
                data["state"]
                .unsqueeze(-2)
                .expand(*obs.shape[:-1], data["state"].shape[-1])
            )
            critic_in = torch.cat([s, obs], dim=-1)
        flat = {
            "obs": obs[mask],
            "action": data["action"][mask],
            "logp": logp_old[mask],
            "adv": torch.from_numpy(adv)[mask],
            "ret": torch.from_numpy(ret)[mask],
            "critic_in": critic_in[mask],
        }
        a = flat["adv"]
        flat["adv"] = (a - a.mean()) / (a.std() + 1e-8) if a.numel() > 1 else a * 0
        m = flat["obs"].shape[0]
        distill = distill_weight(cfg, frames, total_frames)  # this rollout included
        if distill > 0 and rule is not None:  # the rule's action on PPO's states
            flat["rule"] = torch.from_numpy(rule.act(flat["obs"].numpy()))
        actor_on = frames > cfg.critic_warmup
        t1 = time.perf_counter()
        clock["advantages"] += t1 - t0
        stats: dict[str, float] = {}
        weight = entropy_weight(cfg, frames, total_frames)  # this rollout included
        for _ in range(cfg.epochs):
            order = torch.randperm(m, generator=gen)
            for start in range(0, m, cfg.minibatch_size):
                idx = order[start : start + cfg.minibatch_size]
                loss, stats = ppo_loss(
                    actor,
                    critic,
                    {k: v[idx] for k, v in flat.items()},
                    cfg,
                    weight,
                    distill,
                    actor_on,
                )
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                optim.step()
        iterations += 1
        clock["update"] += time.perf_counter() - t1
        metrics = {**stats, "time/collect_fps": n / max(collect_s, 1e-9)}
        if cfg.entropy_coef_end is not None:
            metrics["train/entropy_coef"] = weight
        outcomes, returns = finished_episodes(data.reshape(-1))
        if outcomes:
            episodes += len(outcomes)
            rates = outcome_rates(np.asarray(outcomes))
            metrics.update({f"train/{k}": v for k, v in rates.items()})
            metrics["train/episode_reward"] = float(np.mean(returns))
            pbar.note(succ=metrics["train/success_rate"])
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
        eval_mode="sample",
        obs_size=obs_size,
        n_actions=n_actions,
        nets={"state_dict": detached(actor), "critic_state_dict": detached(critic)},
        frames=frames + kicked.get("kickstart_frames", 0),
        updates=iterations,
        episodes=episodes,
        train_seconds=train_seconds,
        stages=stages,
    )
    ckpt.update(kicked)
    return finish_team_run(ckpt, cfg, team, env_fields, logger)


# --- the registry's interface (baselines.learners) -----------------------------


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> MARLPPOConfig:
    """The config of one run: team ``where``, or setup ``where`` for one seat."""
    return MARLPPOConfig(**{**overrides, **team_run_fields(learner, seed, where)})


#: The tested team policy: the actor's actions, sampled (:func:`trained_team_policy`).
trained_policy = trained_team_policy


CONFIG = MARLPPOConfig

#: Re-tests: the actor's most likely action, or its sampled one.
ACTING = ("greedy", "sample")


def acting_policy(
    learner: Learner, ckpt: dict[str, Any], mode: str, seed: int
) -> TeamGreedyPolicy:
    """The checkpoint acting by ``mode`` (a team of one acts as one learner)."""
    return team_policy_from_checkpoint(ckpt, mode=mode, seed=seed)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: train one team, print its final evaluation."""
    description = "MAPPO / IPPO for segswarm teams."
    return team_main(MARLPPOConfig, train, description, argv)


if __name__ == "__main__":
    raise SystemExit(main())
