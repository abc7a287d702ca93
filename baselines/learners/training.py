"""What the training scripts share around their loops: schedule, clocks, run's end.

:mod:`baselines.learners.ddqn`, :mod:`baselines.learners.value` and
:mod:`baselines.learners.ppo` each keep their own loss and loop; this module holds the
parts they would
otherwise write three times (two times for the team trainers): their configs'
world checks, the rounding of the frame schedule to whole batches, the epsilon
schedule, the split of the wall time, the closing log lines, and - for a team -
its env, checkpoint, final evaluation and command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

import torch
from torchrl.modules import EGreedyModule

from baselines.common import (
    MetricLogger,
    add_dataclass_args,
    dataclass_from_args,
    field_,
    resolve_observation,
    stage_seconds,
    world_fields,
)
from baselines.learners.nets import (
    MARL_FORMAT,
    TeamGreedyPolicy,
    parse_hidden,
    save_checkpoint,
    team_policy_from_checkpoint,
)
from baselines.learners.torchrl_env import TeamTorchEnv
from baselines.scoring.team_evaluate import evaluate_team, summarise_team
from baselines.teams import Team

if TYPE_CHECKING:
    from baselines.learners import Learner

# -- configs --------------------------------------------------------------------


# The fields every training config declares alike: (default, ``--help`` text).
# Each config declares them where its ``--help`` and stored config list them.
_COMMON_FIELDS: dict[str, tuple[Any, str]] = {
    "task": ("", "task of segswarm.tasks ('': the default world)"),
    "sensing": ("local", "sensing while training: local or global"),
    "observation": (
        "",
        "observation: '' (the task's; paper without one) or an env observation",
    ),
    "seed": (0, "seeds torch, numpy, random and the env"),
    "obs_transform": ("symlog", "network input: symlog or none"),
    "torch_threads": (1, "torch intra-op threads (the env is serial)"),
    "out": ("", "output folder: metrics.csv, checkpoint.pt (''=none)"),
    "progress": (True, "progress: a bar on a terminal, else plain lines"),
    "tensorboard": (True, "also log to TensorBoard if it is installed"),
}


def common_field(name: str) -> Any:
    """Field ``name`` as every training config declares it (default and help)."""
    default, help_text = _COMMON_FIELDS[name]
    return field_(default, help_text)


#: The ``--help`` of every training config's ``env`` field (a JSON object).
ENV_FIELD_HELP = "more env config fields (JSON), over task and options"


class WorldConfig:
    """The world and network checks of a training config (a mixin of no field).

    Each config dataclass declares its own fields, in the order of its
    ``--help`` and of its stored ``config``; this adds only methods on the
    fields every one of them has.
    """

    task: str
    env: dict[str, Any]
    sensing: str
    observation: str
    hidden: str

    def take_world_observation(self) -> None:
        """An empty ``observation`` becomes the world's (the task's, ``env`` over it).

        The stored config then names what was trained on.
        """
        self.observation = resolve_observation(self.task, self.env, self.observation)

    def env_fields(self) -> dict[str, Any]:
        """The world's env fields (all but the size): task, options, ``env``."""
        return world_fields(
            self.task, self.env, sensing=self.sensing, observation=self.observation
        )

    def check_network_and_world(self) -> None:
        """Raise on a malformed ``hidden`` or a world the env would refuse."""
        parse_hidden(self.hidden)
        self.env_fields()


# -- schedule -------------------------------------------------------------------


def whole_batches(
    worlds: int, frames_per_batch: int, total_frames: int, random_frames: int = 0
) -> tuple[int, int, int]:
    """The frame schedule rounded up: ``(per batch, total, random)`` frames.

    A batch is whole steps of every world; the run and its uniformly random
    start are whole batches.
    """
    per_batch = worlds * math.ceil(frames_per_batch / worlds)
    total = per_batch * math.ceil(total_frames / per_batch)
    return per_batch, total, per_batch * math.ceil(random_frames / per_batch)


class EpsilonSchedule:
    """Exploration epsilon, linear in frames from ``start`` to ``end``.

    It anneals over ``fraction`` of ``total_frames`` (at least one frame) and
    holds ``end`` after.
    """

    def __init__(
        self, start: float, end: float, fraction: float, total_frames: int
    ) -> None:
        self.start = start
        self.end = end
        self.anneal = max(1, int(fraction * total_frames))

    def __call__(self, frames: int) -> float:
        """Epsilon after ``frames`` frames."""
        return self.start + (self.end - self.start) * min(1.0, frames / self.anneal)

    @staticmethod
    def check(start: float, end: float) -> None:
        """Raise unless ``0 <= end <= start <= 1`` (the configs' ``eps_*``)."""
        if not 0.0 <= end <= start <= 1.0:
            raise ValueError("need 0 <= eps_end <= eps_start <= 1")

    def module(self, spec: Any, **keys: Any) -> EGreedyModule:
        """An ``EGreedyModule`` (torchrl) on this schedule; ``keys`` name its keys."""
        return EGreedyModule(
            spec,
            eps_init=self.start,
            eps_end=self.end,
            annealing_num_steps=self.anneal,
            **keys,
        )


# -- the run's end --------------------------------------------------------------


def run_stages(
    t_start: float,
    setup_s: float,
    env_s: float,
    policy_s: float,
    clock: Mapping[str, float],
) -> tuple[float, dict[str, float]]:
    """The run's seconds since ``t_start`` and their stages (:func:`stage_seconds`).

    ``clock`` holds the collector's time (``"collect"``) and the algorithm's
    own stages, in order.
    """
    train_seconds = time.perf_counter() - t_start
    own = {k: v for k, v in clock.items() if k != "collect"}
    stages = stage_seconds(
        train_seconds, setup_s, env_s, policy_s, clock["collect"], **own
    )
    return train_seconds, stages


def log_final(
    logger: MetricLogger,
    final: Mapping[str, float],
    frames: int,
    train_seconds: float,
    stages: Mapping[str, float],
) -> None:
    """Log the final evaluation and the run's times at ``frames``; close the log."""
    logger.log(
        {
            **final,
            "time/train_seconds": train_seconds,
            **{f"time/{k}_seconds": v for k, v in stages.items()},
            "time/fps": frames / train_seconds,
        },
        frames,
    )
    logger.close()


# -- teams ------------------------------------------------------------------------


class TeamConfig(Protocol):
    """What the team trainers' configs have in common (read here)."""

    __dataclass_fields__: ClassVar[dict[str, Any]]
    algo: str
    team: str
    seed: int
    worlds: int
    hidden: str
    obs_transform: str
    eval_episodes: int
    out: str


C = TypeVar("C", bound=TeamConfig)


def team_env(
    cfg: TeamConfig, team: Team, env_fields: Mapping[str, Any]
) -> tuple[TeamTorchEnv, int, int, int]:
    """The team's ``cfg.worlds`` worlds, their obs size, action count, state size.

    World b is seeded ``seed * worlds + b``: runs with other seeds never share
    a world.
    """
    env = TeamTorchEnv(cfg.worlds, **team.env_fields(), **env_fields)
    env.set_seed(cfg.seed * cfg.worlds)
    obs_size = env.venv.config.obs_size
    n_actions = env.venv.config.n_actions
    state_dim = int(env.observation_spec["state"].shape[-1])
    return env, obs_size, n_actions, state_dim


def machine() -> dict[str, str]:
    """The machine a learner trains on, as its checkpoint records it.

    Training is bit for bit the same for the same seed on the same machine;
    another CPU (another vector instruction set, another BLAS kernel) can round
    differently and end with other weights. The CPU model and torch's CPU
    capability (``AVX2``, ``AVX512``, ...) say whether a learner can be trained
    again here bit for bit.
    """
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:  # not Linux
        pass
    return {
        "cpu": model,
        "cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "torch": str(torch.__version__),
    }


def machine_label(record: Mapping[str, Any] | None) -> str:
    """``record`` (as :func:`machine` writes it) in words: CPU, capability, torch.

    A key the record lacks (an older checkpoint's) reads "?"; no record at all
    reads "not recorded".
    """
    if not record:
        return "not recorded"
    keys = ("cpu", "cpu_capability", "torch")
    return ", ".join(str(record.get(k, "?")) for k in keys)


def team_checkpoint(
    cfg: TeamConfig,
    *,
    eval_mode: str,
    obs_size: int,
    n_actions: int,
    nets: Mapping[str, Any],
    frames: int,
    updates: int,
    episodes: int,
    train_seconds: float,
    stages: dict[str, float],
) -> dict[str, Any]:
    """A team's checkpoint (:data:`~baselines.learners.nets.MARL_FORMAT`).

    ``nets`` are its state dicts: the policy's ``state_dict`` first, then the
    algorithm's own (a critic's, a mixer's).
    """
    return {
        "format": MARL_FORMAT,
        "algo": cfg.algo,
        "eval_mode": eval_mode,
        "config": dataclasses.asdict(cfg),
        "obs_size": obs_size,
        "n_actions": n_actions,
        "hidden": cfg.hidden,
        "obs_transform": cfg.obs_transform,
        **nets,
        "frames": frames,
        "updates": updates,
        "episodes": episodes,
        "train_seconds": train_seconds,
        "update_seconds": stages["update"],
        "stage_seconds": stages,
        "fps": frames / train_seconds,
        "torch_version": str(torch.__version__),
        "machine": machine(),
    }


def finish_team_run(
    ckpt: dict[str, Any],
    cfg: TeamConfig,
    team: Team,
    env_fields: Mapping[str, Any],
    logger: MetricLogger,
) -> dict[str, Any]:
    """Evaluate the trained team, log the run's end, save and return ``ckpt``.

    ``cfg.eval_episodes`` episodes of the checkpoint's own policy (its
    ``eval_mode``), seeded apart from any experiment's test seeds, give its
    ``final_eval``; ``cfg.out`` gets ``checkpoint.pt``.
    """
    final: dict[str, float] = {}
    if cfg.eval_episodes:
        s = summarise_team(
            evaluate_team(
                team_policy_from_checkpoint(ckpt),
                team,
                cfg.eval_episodes,
                seed=10_000_000 + cfg.seed,
                **env_fields,
            )
        )
        final = {
            "eval/success_rate": s["success_rate"],
            "eval/team_success": s["team_success"],
        }
        ckpt["final_eval"] = final
    frames, seconds = ckpt["frames"], ckpt["train_seconds"]
    log_final(logger, final, frames, seconds, ckpt["stage_seconds"])
    ckpt["curves"] = logger.curves  # the training curve, final evaluation included
    if cfg.out:
        save_checkpoint(ckpt, Path(cfg.out) / "checkpoint.pt")
    return ckpt


def team_main(
    cls: type[C],
    train: Callable[[C], dict[str, Any]],
    description: str,
    argv: Sequence[str] | None,
) -> int:
    """A team trainer's command line: train one team, print its final evaluation."""
    parser = argparse.ArgumentParser(description=description)
    add_dataclass_args(parser, cls)
    cfg = dataclass_from_args(cls, parser.parse_args(argv))
    ckpt = train(cfg)
    print(
        f"{cfg.algo} {cfg.team}: {ckpt['frames']} frames in "
        f"{ckpt['train_seconds']:.0f} s "
        f"({ckpt['fps']:.0f} frames/s), final eval {ckpt.get('final_eval', {})}"
    )
    return 0


# -- the registry's interface, shared by the team trainers ----------------------


def team_run_fields(learner: Learner, seed: int, where: str) -> dict[str, Any]:
    """The fields a registry entry fixes in a team trainer's config for one run.

    ``where`` is the team, or for a one-seat learner (``learner.seats ==
    "one"``) the setup, whose team is then the algorithm with one learner placed
    as the single-learner env places it (``SETUP/k1/random``).
    """
    team = where if learner.seats == "team" else f"{where}/k1/random"
    return {"algo": learner.algo, "team": team, "seed": seed, "progress": True}


def trained_team_policy(
    learner: Learner, ckpt: dict[str, Any], seed: int
) -> TeamGreedyPolicy:
    """A team checkpoint's tested policy, acting in its ``eval_mode`` (``seed``)."""
    return team_policy_from_checkpoint(ckpt, seed=seed)
