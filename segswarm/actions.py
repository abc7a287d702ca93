"""The learners' actions: checking them, and what each one does.

Action a < q sets the learner's velocity to w (cos α_a, sin α_a), α_a = π/q +
a·2π/q − π the centre of sector a (the paper's eq. 3). The paper lists q + 1
actions but its eq. 3 gives only these q directions; ``action_set`` says what,
if anything, the extra one is: ``"sectors+goal"`` (the default: Discrete(q + 1),
action q heads straight to the learner's goal at speed w), ``"sectors"``
(Discrete(q), eq. 3 alone) or ``"sectors+stay"`` (Discrete(q + 1), action q
stands still).

>>> import numpy as np
>>> directions = sector_directions(4)  # centres at -135, -45, 45, 135 degrees
>>> v = action_velocities(np.array([2, 4]), np.array([[0.0, 2.0]] * 2), directions, 1.0)
>>> np.round(v, 3).tolist()
[[0.707, 0.707], [0.0, 1.0]]
>>> parse_action("learner_0", np.int64(3), 5), parse_action("learner_0", 2.0, 5)
(3, 2)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from segswarm._validate import shown
from segswarm.sim.sensing import sector_centres

#: What the learners' actions are: ``"sectors+goal"``, ``"sectors"``,
#: ``"sectors+stay"`` (module doc).
ACTION_SETS = ("sectors+goal", "sectors", "sectors+stay")


def action_count(q: int, action_set: str = "sectors+goal") -> int:
    """The size of the Discrete action space: q, plus one unless ``"sectors"``."""
    return q if action_set == "sectors" else q + 1


def sector_directions(q: int) -> np.ndarray:
    """(q, 2) unit vectors along the sector centres: action a's direction."""
    alpha = sector_centres(q)
    return np.stack([np.cos(alpha), np.sin(alpha)], axis=1)


def action_velocities(
    actions: np.ndarray,
    to_goal: np.ndarray,
    directions: np.ndarray,
    speed: float | np.ndarray,
    action_set: str = "sectors+goal",
) -> np.ndarray:
    """(j, 2) velocities of learners taking ``actions``.

    Args:
        actions: (j,) ints in [0, q] ([0, q) for ``"sectors"``).
        to_goal: (j, 2) each learner's offset to its goal (used by action q).
        directions: (q, 2) :func:`sector_directions`.
        speed: w, m/s; scalar, or (j,) each learner's (its group's speed).
        action_set: What action q is (:data:`ACTION_SETS`).
    """
    q = directions.shape[0]
    # Rows 0..q-1 are sector centres; action q's row is replaced by the
    # learner's own unit vector to its goal, or by zero (stay).
    vel = directions[np.minimum(actions, q - 1)]
    is_goal = actions == q
    if is_goal.any() and action_set == "sectors+stay":
        vel[is_goal] = 0.0
    elif is_goal.any():
        off = to_goal[is_goal]
        dist = np.sqrt(off[:, 0] ** 2 + off[:, 1] ** 2)
        vel[is_goal] = off / np.maximum(dist, 1e-12)[:, None]
    if np.ndim(speed):
        return np.asarray(speed, dtype=np.float64)[:, None] * vel
    return speed * vel


def parse_actions(
    actions: Any, live: list[str], agents: list[str], n_act: int
) -> np.ndarray:
    """(len(live),) the live agents' actions, from a dict agent -> action.

    Actions of known agents that are not live are ignored.

    Raises:
        TypeError, ValueError: ``actions`` is not a dict, names an unknown
            agent, misses a live one, or holds an invalid action.
    """
    if not isinstance(actions, dict):
        raise TypeError(
            f"actions must be a dict agent -> int: got {type(actions).__name__}"
        )
    known = set(agents)
    for a in actions:
        if a not in known:
            raise ValueError(f"unknown agent {a!r} in actions: agents are {agents}")
    out = np.zeros(len(live), dtype=np.intp)
    for idx, a in enumerate(live):
        if a not in actions:
            raise ValueError(f"missing action for live agent {a!r} (live: {live})")
        out[idx] = parse_action(a, actions[a], n_act)
    return out


def parse_action(agent: str, value: Any, n_act: int, *, label: str = "") -> int:
    """One agent's action as an int in [0, n_act), or a TypeError/ValueError.

    Accepts Python and numpy ints, one-element arrays and integral floats;
    refuses bools, strings, non-integral or out-of-range values. Messages name
    ``label`` (default: "action for 'learner_0'") and the valid range.
    """
    what = label or f"action for {agent!r}"
    valid = f"an int in [0, {n_act})"
    if isinstance(value, int) and not isinstance(value, bool):
        # Python ints beyond int64 would make an object array below.
        if not 0 <= value < n_act:
            raise ValueError(f"{what} must be in [0, {n_act}): got {shown(value)}")
        return int(value)
    if isinstance(value, (str, bytes, dict, set)):
        raise TypeError(
            f"{what} must be {valid}: got {type(value).__name__} {shown(value)}"
        )
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested lists and the like
        raise TypeError(f"{what} must be {valid}: got {shown(value)}") from None
    if arr.dtype == bool:
        raise TypeError(f"{what} must be {valid}, not a bool")
    if arr.dtype.kind not in "iuf":
        raise TypeError(
            f"{what} must be {valid}: got {type(value).__name__} {shown(value)}"
        )
    if arr.size != 1:
        raise ValueError(f"{what} must be one int in [0, {n_act}): got {shown(value)}")
    item = arr.reshape(()).item()
    if isinstance(item, float) and (not math.isfinite(item) or item != int(item)):
        raise ValueError(f"{what} must be {valid}: got {shown(value)}")
    if not 0 <= item < n_act:
        raise ValueError(f"{what} must be in [0, {n_act}): got {shown(item)}")
    return int(item)


__all__ = [
    "ACTION_SETS",
    "action_count",
    "action_velocities",
    "parse_action",
    "parse_actions",
    "sector_directions",
]
