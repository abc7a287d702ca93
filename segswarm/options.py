"""Checking ``reset(options=...)`` before anything is drawn or built.

:func:`check_options` validates the ``groups``, ``goals`` and ``learner_robots``
options against the config and returns a copy holding them as clean numpy
arrays; ``positions`` (and its geometry: overlaps, extent) is checked where the
scene is built, by :func:`segswarm.sim.spawn.scene_from_options`, which also
warns about unknown option names. A bad option raises :class:`TypeError` (a
wrong type) or :class:`ValueError` (a wrong shape or value) naming it and what
it must be. An option set to ``None`` counts as not given.

>>> from segswarm.config import SegregationConfig
>>> cfg = SegregationConfig(n_groups=2, robots_per_group=2, n_learners=0)
>>> check_options(cfg, {"groups": [1, 0, 1, 0], "learner_robots": []})
{'groups': array([1, 0, 1, 0]), 'learner_robots': array([], dtype=int64)}
>>> check_options(cfg, {"goals": [[0.0, 1.0], [float("nan"), 0.0]]})
Traceback (most recent call last):
...
ValueError: options['goals'] must be finite (no NaN or inf)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from segswarm._validate import shown
from segswarm.config import SegregationConfig
from segswarm.sim.spawn import Scene, place_learners, scene_from_options, spawn


def _array(name: str, value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` as an array of ``shape`` holding ``what`` ("ints" or "reals")."""
    label = f"options[{name!r}]"
    if isinstance(value, (str, bytes, dict, set)):
        raise TypeError(
            f"{label} must be an array of {what} of shape {shape}: "
            f"got {type(value).__name__} {shown(value)}"
        )
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists and the like
        raise TypeError(
            f"{label} must be an array of {what} of shape {shape}: {exc}"
        ) from None
    # An empty list is float64 to numpy, but it is the right answer where no
    # entry is wanted (no learners: no learner robots).
    if arr.size == 0 and arr.dtype == np.float64 and what == "ints":
        arr = arr.astype(np.int64)
    kinds = "iu" if what == "ints" else "iuf"
    if arr.dtype.kind not in kinds:
        raise TypeError(f"{label} must hold {what}: got dtype {arr.dtype}")
    if arr.shape != shape:
        raise ValueError(f"{label} must have shape {shape}: got {arr.shape}")
    return arr


def _int_array(name: str, value: Any, shape: tuple[int, ...], high: int) -> np.ndarray:
    """An int array of ``shape`` with entries in [0, high), as int64."""
    arr = _array(name, value, shape, "ints")
    # Range first: a uint64 above int64's range would wrap when cast.
    if arr.size and (arr.min() < 0 or arr.max() >= high):
        raise ValueError(
            f"options[{name!r}] must be ints in [0, {high}): got min {arr.min()}, "
            f"max {arr.max()}"
        )
    return arr.astype(np.int64)


def check_options(config: SegregationConfig, options: Any) -> dict[str, Any] | None:
    """``options`` with ``groups``, ``goals``, ``learner_robots`` checked.

    Returns:
        None for None, else a new dict: those options as int64 / float64
        arrays, every other entry as given.

    Raises:
        TypeError, ValueError: naming the option and its valid shape or range.
    """
    if options is None:
        return None
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None: got {type(options).__name__}")
    n, m, k = config.n_robots, config.n_groups, config.num_learners
    out = dict(options)
    if options.get("groups") is not None:
        groups = _int_array("groups", options["groups"], (n,), m)
        counts = np.bincount(groups, minlength=m)
        if not np.all(counts == config.robots_per_group):
            raise ValueError(
                f"options['groups'] must give every group robots_per_group="
                f"{config.robots_per_group} robots: counts {counts.tolist()}"
            )
        out["groups"] = groups
    if options.get("goals") is not None:
        goals = _array("goals", options["goals"], (m, 2), "reals")
        goals = goals.astype(np.float64)
        if not np.all(np.isfinite(goals)):
            raise ValueError("options['goals'] must be finite (no NaN or inf)")
        out["goals"] = goals
    if options.get("learner_robots") is not None:
        robots = _int_array("learner_robots", options["learner_robots"], (k,), n)
        if np.unique(robots).size != k:
            raise ValueError(
                f"options['learner_robots'] must be {k} distinct robots: got "
                f"{robots.tolist()}"
            )
        out["learner_robots"] = robots
    return out


__all__ = ["check_options", "initial_scene"]


def initial_scene(
    config: SegregationConfig,
    rng: np.random.Generator,
    options: dict[str, Any] | None = None,
) -> tuple[Scene, np.ndarray]:
    """An episode's start: the scene and the robot each learner drives.

    ``options`` (``positions``, ``groups``, ``goals``, ``learner_robots``) fix
    parts of it, the rest comes from the layout and ``rng``. A bad option
    raises (TypeError or ValueError) with ``rng`` rolled back to where it was.
    """
    # Checked before the generator is touched; positions where the scene is built.
    options = check_options(config, options)
    state = rng.bit_generator.state
    try:
        if options:
            scene, learners = scene_from_options(config, options, rng)
        else:
            scene, learners = spawn(config, rng), None
        if learners is None:
            learners = place_learners(config, scene.groups, rng)
    except (TypeError, ValueError):
        rng.bit_generator.state = state
        raise
    return scene, learners
