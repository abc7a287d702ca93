"""A toy learner, registered only by the registry test (``test_registry.py``).

It shows what an algorithm module owes :mod:`baselines.learners`: a config,
``make_config``, ``train``, ``trained_policy``, ``CONFIG`` and ``main``. The
"learning" is a bandit over constant actions: each action is held for whole
episodes in turn, and the one with the best mean reward per step is kept. It
works for one seat (``seats="one"``: a team of one) and for teams (every
learner takes the same action).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.common import resolve_observation, world_fields
from baselines.learners import Learner
from baselines.teams import Team, make_team_env

FORMAT = "segswarm-toy-v1"


@dataclass(frozen=True)
class ToyConfig:
    """The toy's settings: where it trains, for how long, in which world."""

    setup: str = ""
    team: str = ""
    seed: int = 0
    total_frames: int = 60
    max_steps: int = 20
    task: str = ""
    env: dict[str, Any] = field(default_factory=dict)
    observation: str = ""
    out: str = ""
    progress: bool = False
    tensorboard: bool = False


def make_config(
    learner: Learner, seed: int, where: str, overrides: dict[str, Any]
) -> ToyConfig:
    """One run's config: a setup for one seat, a team for a team."""
    place = {"team": where} if learner.seats == "team" else {"setup": where}
    return ToyConfig(**{**overrides, **place, "seed": seed})


def train(cfg: ToyConfig) -> dict[str, Any]:
    """Hold each action for whole episodes in turn; keep the best per step."""
    t0 = time.perf_counter()
    team = Team.parse(cfg.team or f"{cfg.setup}/k1/random")
    observation = resolve_observation(cfg.task, cfg.env, cfg.observation)
    env = make_team_env(
        team,
        **world_fields(cfg.task, cfg.env, observation=observation),
        max_steps=cfg.max_steps,
    )
    n_actions = int(env.action_space(env.possible_agents[0]).n)
    totals, steps = np.zeros(n_actions), np.zeros(n_actions)
    seen: set[bytes] = set()
    frames, episode = 0, 0
    while frames < cfg.total_frames:
        action = episode % n_actions
        obs, _ = env.reset(seed=cfg.seed + episode)
        while env.agents and frames < cfg.total_frames:
            obs, rewards, *_ = env.step(dict.fromkeys(env.agents, action))
            seen.update(np.asarray(o).tobytes() for o in obs.values())
            totals[action] += sum(rewards.values())
            steps[action] += 1
            frames += 1
        episode += 1
    env.close()
    means = np.where(steps > 0, totals / np.maximum(steps, 1), -np.inf)
    seconds = time.perf_counter() - t0
    return {
        "format": FORMAT,
        "config": {
            **dataclasses.asdict(cfg),
            "sensing": "local",
            "observation": observation,
        },
        "action": int(np.argmax(means)),
        "n_actions": n_actions,
        "frames": frames,
        "train_seconds": seconds,
        "fps": frames / max(seconds, 1e-9),
        "explored_states": len(seen),
    }


def trained_policy(learner: Learner, ckpt: dict[str, Any], seed: int) -> Callable:
    """The kept action, for one observation or a team's stacked ones."""
    action = int(ckpt["action"])

    def policy(obs: Any) -> Any:
        obs = np.asarray(obs)
        return action if obs.ndim == 1 else np.full(len(obs), action, np.int64)

    return policy


CONFIG = ToyConfig


def main(argv: list[str]) -> int:
    """A toy has no command line of its own."""
    print("toy learner: no options", argv)
    return 0
