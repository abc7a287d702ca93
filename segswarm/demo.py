"""A whole crossing, for demos: the episode, then the swarm until it arrives.

The PettingZoo episode ends when every learner finished (or at ``max_steps``);
a demo goes on from there: the finished learners' robots are the scripted
policy's, as in the episode (see :doc:`design`), so the scripted swarm keeps
moving until every group has arrived (its mean distance to its goal under
``r2``, the success rule) or the step budget is spent. The learners stay
marked (a ring) with their outcome and the step it came at.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from segswarm.env import OUTCOMES, SegregationEnv
from segswarm.render import Overlay


@dataclass
class Crossing:
    """What :func:`run_crossing` saw.

    Attributes:
        frames: The rendered frames (every ``every``-th step, first and last).
        outcomes: Each learner's outcome name and the step it finished at.
        steps: Control steps run (episode and epilogue).
        episode_steps: Steps until the PettingZoo episode ended.
        arrived: Every group reached its goal within the budget.
        contacts: Contact onsets over the whole run.
    """

    frames: list[np.ndarray] = field(default_factory=list)
    outcomes: dict[str, tuple[str, int]] = field(default_factory=dict)
    steps: int = 0
    episode_steps: int = 0
    arrived: bool = False
    contacts: int = 0


def all_arrived(env: SegregationEnv) -> bool:
    """Every group's mean distance to its goal is under ``r2``."""
    ep = env.episode
    d = ep.sensing.group_goal_distance
    return bool(np.all(d < env.config.r2))


def _scripted_step(env: SegregationEnv) -> None:
    """One step of the swarm alone, after the episode (every robot scripted)."""
    ep = env.episode
    none = np.zeros(0, dtype=np.intp)
    ep.advance(ep.command(ep.scripted_velocities(), none, none))


def _notes(outcomes: dict[str, tuple[str, int]], agents: list[str]) -> list[str]:
    lines = []
    for a in agents:
        if a in outcomes:
            name, step = outcomes[a]
            lines.append(f"{a}: {name} at step {step}")
        else:
            lines.append(f"{a}: running")
    return lines


def run_crossing(
    env: SegregationEnv,
    control: Callable[[np.ndarray], Any],
    steps: int,
    every: int = 1,
    seed: int | None = None,
    legend: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> Crossing:
    """Run an episode of ``env`` (``render_mode="rgb_array"``), then its epilogue.

    Args:
        env: A fresh env in ``rgb_array`` mode; it is reset with ``seed``.
        control: obs -> action of every learner.
        steps: The step budget (episode and epilogue together).
        every: Keep every k-th frame (the first and the last are always kept).
        seed: The reset seed.
        legend: Draw the legend on every frame.
        progress: Called with (step, steps) after every step.
    """
    if env.render_mode != "rgb_array":
        raise ValueError(
            f"run_crossing needs render_mode='rgb_array': got {env.render_mode!r}"
        )
    out = Crossing()
    obs, _ = env.reset(seed=seed)
    agents = list(env.possible_agents)
    robots = [int(r) for r in env.episode.learner_robots]

    env.render()  # builds the renderer
    renderer = env._renderer

    def frame() -> np.ndarray:
        overlay = Overlay(
            marked=robots, notes=_notes(out.outcomes, agents), legend=legend
        )
        return np.asarray(renderer.draw(env.snapshot(), overlay))

    out.frames.append(frame())
    for t in range(steps):
        if not env.episode_over:
            live = env.live_agents
            obs, _, term, trunc, infos = env.step({a: control(obs[a]) for a in live})
            for a in live:
                if term.get(a) or trunc.get(a):
                    code = int(infos[a]["outcome"])
                    out.outcomes[a] = (OUTCOMES[code], env.step_count)
            if env.episode_over:
                out.episode_steps = env.step_count
        else:
            _scripted_step(env)
        out.steps = t + 1
        finished = (env.episode_over or not agents) and all_arrived(env)
        if t % every == 0 or finished or t + 1 == steps:
            out.frames.append(frame())
        if progress is not None:
            progress(t + 1, steps)
        if finished:
            out.arrived = True
            break
        if env.episode_over and env.step_count >= env.config.max_steps:
            break  # the episode timed out: its time is up
    if not out.episode_steps:
        out.episode_steps = env.step_count
    out.contacts = int(env.collisions_so_far)
    return out


__all__ = ["Crossing", "all_arrived", "run_crossing"]
