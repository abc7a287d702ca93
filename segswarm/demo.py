"""A whole crossing, for demos: the episode, then the swarm until it arrives.

The PettingZoo episode ends when every learner finished (or at ``max_steps``);
a demo goes on from there: the finished learners' robots are the scripted
policy's, as in the episode (see :doc:`design`), so the scripted swarm keeps
moving until every group has arrived (its mean distance to its goal under
``r2``, the success rule) or the step budget is spent. The learners stay
marked (a ring) with their outcome and the step it came at.

:func:`run_crossing` renders the frames (``rgb_array``); with
``capture=record_frame`` it keeps each step's positions instead, and
:func:`episode_record` turns that into the JSON document ``segswarm record``
writes (format ``segswarm-episode/1``) and the docs' episode viewer plays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from segswarm.env import OUTCOMES, SegregationEnv
from segswarm.render import Overlay
from segswarm.setups import format_setup

EPISODE_FORMAT = "segswarm-episode/1"


@dataclass
class Crossing:
    """What :func:`run_crossing` saw.

    Attributes:
        frames: What ``capture`` returned (every ``every``-th step, first and
            last): rendered frames by default.
        outcomes: Each learner's outcome name and the step it finished at.
        steps: Control steps run (episode and epilogue).
        episode_steps: Steps until the PettingZoo episode ended.
        arrived: Every group reached its goal within the budget.
        contacts: Contact onsets over the whole run.
    """

    frames: list[Any] = field(default_factory=list)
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


def _picture(
    env: SegregationEnv, agents: list[str], legend: bool
) -> Callable[[SegregationEnv, Crossing], np.ndarray]:
    """The rendering capture: the frame with rings, outcome notes and legend."""
    env.render()  # builds the renderer
    renderer = env._renderer
    robots = [int(r) for r in env.episode.learner_robots]

    def draw(env: SegregationEnv, out: Crossing) -> np.ndarray:
        notes = _notes(out.outcomes, agents)
        overlay = Overlay(marked=robots, notes=notes, legend=legend)
        return np.asarray(renderer.draw(env.snapshot(), overlay))

    return draw


def record_frame(env: SegregationEnv, out: Crossing) -> dict[str, Any]:
    """A recorded frame: the step, every robot's position (mm), live learners."""
    pos = np.round(env.positions, 3)
    return {
        "step": int(env.step_count),
        "pos": pos.tolist(),
        "active": [bool(a) for a in env.episode.active],
    }


def episode_record(
    env: SegregationEnv, crossing: Crossing, **meta: Any
) -> dict[str, Any]:
    """The JSON document of a crossing recorded with :func:`record_frame`.

    Holds the sensor geometry, groups, goals, the learners' robots and agent
    ids, their outcomes and every frame; ``meta`` (seed, policies) is added.
    """
    cfg = env.config
    frames = crossing.frames
    xy = np.array([f["pos"] for f in frames]).reshape(-1, 2)
    extent = float(np.abs(np.concatenate([xy, env.goals])).max() + cfg.r2 + 0.25)
    return {
        "format": EPISODE_FORMAT,
        "setup": format_setup(cfg.robots_per_group, cfg.n_groups),
        **meta,
        "r1": cfg.r1,
        "r2": cfg.r2,
        "n_sectors": cfg.n_sectors,
        "robot_radius": cfg.robot_radius,
        "extent": round(extent, 3),
        "groups": [int(g) for g in env.groups],
        "goals": np.round(env.goals, 3).tolist(),
        "learners": [int(r) for r in env.episode.learner_robots],
        "agents": list(env.possible_agents),
        "outcomes": {
            a: {"outcome": name, "step": step}
            for a, (name, step) in crossing.outcomes.items()
        },
        "arrived": crossing.arrived,
        "steps": crossing.steps,
        "frames": frames,
    }


def run_crossing(
    env: SegregationEnv,
    control: Callable[[np.ndarray], Any],
    steps: int,
    every: int = 1,
    seed: int | None = None,
    legend: bool = True,
    progress: Callable[[int, int], None] | None = None,
    capture: Callable[[SegregationEnv, Crossing], Any] | None = None,
) -> Crossing:
    """Run an episode of ``env``, then its epilogue; capture frames on the way.

    Args:
        env: A fresh env in ``rgb_array`` mode; it is reset with ``seed``.
        control: obs -> action of every learner.
        steps: The step budget (episode and epilogue together).
        every: Keep every k-th frame (the first and the last are always kept).
        seed: The reset seed.
        legend: Draw the legend on every frame.
        progress: Called with (step, steps) after every step.
        capture: (env, crossing so far) -> a frame; default: the rendered
            picture (needs ``render_mode="rgb_array"``); :func:`record_frame`
            keeps positions instead.
    """
    if capture is None and env.render_mode != "rgb_array":
        raise ValueError(
            f"run_crossing needs render_mode='rgb_array': got {env.render_mode!r}"
        )
    out = Crossing()
    obs, _ = env.reset(seed=seed)
    agents = list(env.possible_agents)
    if capture is None:
        capture = _picture(env, agents, legend)

    def frame() -> Any:
        return capture(env, out)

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


__all__ = [
    "EPISODE_FORMAT",
    "Crossing",
    "all_arrived",
    "episode_record",
    "record_frame",
    "run_crossing",
]
