"""How a learner's episode ends: the outcome codes and the one rule that judges them.

Every part of segswarm that asks "how did this robot's episode end?" - the env,
the vector env, the baselines' evaluation and the multi-agent study's scoring
of scripted robots - uses :func:`judge`, so the rule lives in one place. A caller
holding a step's arrays (an env's contacts, its neighbour search's sensor, the
groups' goal distances) calls :func:`judge_robots`, which feeds :func:`judge`
exactly as the episode does for its learners:

* **collision**: the robot's disc touched another robot's disc this step;
* **obstacle**: its disc touched a static obstacle of the map this step (never
  on the empty map, which has none);
* **lost**: no robot of its own group within r2; **captured** is a loss where,
  at that step, other-group robots lie within r2 in at least half of its q
  angular sectors (surrounded by robots that are not its group's);
* **success**: its group's mean distance to the goal (the robot included) < r2.

Priority when several hold in one step: collision > obstacle > lost/captured >
success.
**timeout** is given by the episode's clock (``max_steps``), not by this rule.

:func:`reward` is what a learner earns at a step, from its outcome (``+r``
success, ``-r`` a failure, an obstacle contact included: like a collision, it
is a crash the learner could have avoided) or else from its progress towards
the goal.

>>> import numpy as np
>>> judge(
...     in_contact=np.array([True, False, False, False]),
...     has_mate=np.array([False, False, False, True]),
...     other_sectors=np.array([0, 4, 1, 0]),
...     group_arrived=np.array([True, False, False, True]),
...     n_sectors=8,
... ).tolist()
[2, 4, 3, 1]
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from segswarm.sim.contacts import in_contact


class Outcome(IntEnum):
    """A learner's outcome code, as reported in ``infos[agent]["outcome"]``."""

    RUNNING = 0
    SUCCESS = 1
    COLLISION = 2
    LOST = 3
    CAPTURED = 4
    TIMEOUT = 5
    OBSTACLE = 6

    @property
    def label(self) -> str:
        """The lower-case name used in tables and docs (``"captured"``)."""
        return self.name.lower()

    @property
    def is_failure(self) -> bool:
        """True for collision, obstacle, lost and captured (the terminal failures)."""
        return self in FAILURES

    @property
    def terminates(self) -> bool:
        """True for the outcomes that end the learner's episode by termination."""
        return self in TERMINAL


FAILURES = frozenset(
    {Outcome.COLLISION, Outcome.OBSTACLE, Outcome.LOST, Outcome.CAPTURED}
)
TERMINAL = frozenset({Outcome.SUCCESS, *FAILURES})
# Plain-int codes for array work (numpy converts an enum member on every use).
_RUNNING, _SUCCESS, _COLLISION, _LOST, _CAPTURED = (int(o) for o in tuple(Outcome)[:5])
_OBSTACLE = int(Outcome.OBSTACLE)
# Lookup tables indexed by code: whether it is a failure / ends the episode.
_FAILURE_TABLE = np.array([o in FAILURES for o in Outcome])
_TERMINAL_TABLE = np.array([o in TERMINAL for o in Outcome])
# Names in code order, for tables: OUTCOMES[code] is the label.
OUTCOMES = tuple(o.label for o in Outcome)


def captured_threshold(n_sectors: int) -> int:
    """Sectors holding other-group robots that make a loss a capture: ceil(q / 2)."""
    return math.ceil(n_sectors / 2)


def judge(
    *,
    in_contact: np.ndarray,
    has_mate: np.ndarray,
    other_sectors: np.ndarray,
    group_arrived: np.ndarray,
    n_sectors: int,
    obstacle_contact: np.ndarray | None = None,
) -> np.ndarray:
    """The outcome of each judged robot at this step (0 while it runs on).

    Args:
        in_contact: (k,) bool, the robot touched another robot this step.
        has_mate: (k,) bool, an own-group robot lies within r2.
        other_sectors: (k,) the number of angular sectors (of q) holding an
            other-group robot within r2.
        group_arrived: (k,) bool, the robot's group mean distance to its goal
            is below r2.
        n_sectors: q.
        obstacle_contact: (k,) bool, the robot touched a static obstacle this
            step; None (the empty map): no robot did.

    Returns:
        (k,) int64 :class:`Outcome` codes (RUNNING, SUCCESS, COLLISION,
        OBSTACLE, LOST or CAPTURED; never TIMEOUT).
    """
    contact = np.asarray(in_contact, dtype=bool)
    mate = np.asarray(has_mate, dtype=bool)
    arrived = np.asarray(group_arrived, dtype=bool)
    captured = np.asarray(other_sectors) >= captured_threshold(n_sectors)
    lost = np.where(captured, _CAPTURED, _LOST)
    out = np.where(arrived, _SUCCESS, _RUNNING)
    out = np.where(~mate, lost, out)
    if obstacle_contact is not None:
        out = np.where(np.asarray(obstacle_contact, dtype=bool), _OBSTACLE, out)
    out = np.where(contact, _COLLISION, out)
    return out.astype(np.int64)


def judge_robots(
    robots: np.ndarray,
    groups: np.ndarray,
    *,
    contacts: np.ndarray,
    obstacle_contacts: np.ndarray,
    has_mate: np.ndarray,
    other_sectors: np.ndarray,
    group_goal_distance: np.ndarray,
    r2: float,
    n_sectors: int,
) -> np.ndarray:
    """The outcome of each of ``robots`` after a step, from the step's arrays.

    :func:`judge` fed as :meth:`segswarm.episode.Episode.judge` feeds it for
    its learners, for any robots, learners or scripted: an env gives the inputs
    as ``env.last_contacts``, ``env.last_obstacle_contacts``, the sensor
    :func:`segswarm.sim.sensing.learner_sensor` on ``env.neighbors`` and
    :func:`segswarm.sim.metrics.group_goal_distance` on ``env.positions``.

    Args:
        robots: (k,) indices of the judged robots.
        groups: (n,) every robot's group.
        contacts: (c, 2) robot pairs that touched during the step.
        obstacle_contacts: (c, 2) (robot, obstacle) pairs that touched during
            the step (none on the empty map).
        has_mate: (k,) bool, the judged robot's sensor: an own-group robot
            lies within r2.
        other_sectors: (k,) its sensor's sectors holding other-group robots
            within r2.
        group_goal_distance: (m,) each group's mean distance to its goal, m.
        r2: The sensing (and "lost", and arrival) radius, m.
        n_sectors: q.

    Returns:
        (k,) int64 :class:`Outcome` codes, as :func:`judge` (never TIMEOUT: the
        episode's clock gives that).
    """
    robots = np.asarray(robots, dtype=np.intp)
    groups = np.asarray(groups)
    n = groups.shape[0]
    hits = np.asarray(obstacle_contacts, dtype=np.intp).reshape(-1, 2)
    on_obstacle = np.zeros(n, dtype=bool)
    on_obstacle[hits[:, 0]] = True
    return judge(
        in_contact=in_contact(np.asarray(contacts, dtype=np.intp), n)[robots],
        has_mate=has_mate,
        other_sectors=other_sectors,
        group_arrived=np.asarray(group_goal_distance)[groups[robots]] < r2,
        n_sectors=n_sectors,
        obstacle_contact=on_obstacle[robots],
    )


def is_failure(outcomes: np.ndarray) -> np.ndarray:
    """Elementwise: the code is collision, obstacle, lost or captured."""
    return _FAILURE_TABLE[np.asarray(outcomes)]


def is_terminal(outcomes: np.ndarray) -> np.ndarray:
    """Elementwise: the code ends the robot's episode (success or a failure)."""
    return _TERMINAL_TABLE[np.asarray(outcomes)]


def reward(
    outcomes: np.ndarray,
    distance_change: np.ndarray,
    reward_scale: float,
    max_steps: int,
) -> np.ndarray:
    """(k,) float64 rewards of a step (the paper's §3.2, r = ``reward_scale``).

    ``+r`` on success, ``-r`` on collision, obstacle, lost or captured;
    otherwise ``+r/ω`` when the robot's distance to its goal decreased this
    step (``distance_change < 0``), ``-r/ω`` when it increased and 0 when it did
    not change (ω = ``max_steps``).
    """
    r, omega = reward_scale, max_steps
    delta = np.asarray(distance_change)
    shaping = np.where(delta < 0, r / omega, np.where(delta > 0, -r / omega, 0.0))
    codes = np.asarray(outcomes)
    out = np.where(codes == _SUCCESS, r, np.where(is_failure(codes), -r, shaping))
    return out.astype(np.float64)


__all__ = [
    "FAILURES",
    "OUTCOMES",
    "TERMINAL",
    "Outcome",
    "captured_threshold",
    "is_failure",
    "is_terminal",
    "judge",
    "judge_robots",
    "reward",
]
