"""A parametric family of memoryless rules for the learner's seat.

A rule maps one learner's observation to one action of the env's action set,
reading only what the learner reads (the env card's observation: the signed
sector counts of the disc σ1 and the ring σ2, then the goal's unit vector and
distance with ``"+goal"``, then each sector's nearest obstacle with
``"+obstacles"``). It keeps no memory and draws no random numbers, so a rule is
a pure function of the observation and the parameters: the family the search
of :mod:`baselines.scoring.search` explores to set a task's *searched floor*.

**Scores.** Every candidate action gets a score, a weighted sum of features,
and the rule takes the best (ties go to the lowest action index, after
rounding scores to 1e-9 so that sectors at mirrored angles tie exactly).
The observation holds net counts, own minus other, so a sector's "own" count
below is its positive part ``max(s, 0)`` and its "other" count the negative
part ``max(-s, 0)``: a sector holding one of each reads as empty, to the rule as
to any learner.

For the sector move a (towards the centre of sector a, unit vector ``u_a``),
with ``P1, N1`` the own and other parts of σ1, ``P2, N2`` those of σ2, and
``adj(X)_a = X_{a-1} + X_{a+1}`` (sectors wrap around):

- ``own1 * P1_a + own1_adj * adj(P1)_a``: mates in the disc in that direction
  (a negative weight keeps clear of them: moving at full speed into a mate
  within r1 is how most heuristic episodes end);
- ``oth1 * N1_a + oth1_adj * adj(N1)_a``: other-group robots in the disc;
- ``own2 * P2_a + own2_adj * adj(P2)_a``: mates in the ring (follow them);
- ``oth2 * N2_a + oth2_adj * adj(N2)_a``: other-group robots in the ring;
- ``mass * cos(u_a, m)``, where ``m = Σ_j (P1_j + P2_j) u_j`` points to the
  sensed mates' mass (0 when no mate is sensed): rejoin the group;
- ``rejoin * cos(u_a, m)`` only while the disc holds no mate: a pull to the
  group's mass that acts once the learner has drifted to its edge;
- ``slide * (1 - cos²(u_a, m))``: moving across the mass direction, along
  the group rather than into or out of it (0 when no mate is sensed);
- ``away * cos(u_a, -h)``, where ``h = Σ_j (N1_j + N2_j) u_j`` points to the
  sensed other-group robots: keep away from them;
- ``goal * cos(u_a, g)`` with ``g`` the observed goal unit vector (0 without
  ``"+goal"``): go to the goal;
- ``obst * c_a² + obst_adj * (c_{a-1}² + c_{a+1}²)``, where
  ``c = 1 - d`` is each sector's obstacle closeness (``d`` the observed
  obstacle distance as a fraction of r2; 0 without ``"+obstacles"``): keep
  clear of walls, the squared closeness making near ones count most.

The extra action q, where the action set has one, is scored by
``x_bias + x_own1 ΣP1 + x_oth1 ΣN1 + x_own2 ΣP2 + x_oth2 ΣN2`` (totals over
sectors). For the goal move (``"sectors+goal"``) with the goal direction
observed, the score of the sector nearest that direction is added as well,
since the goal move heads that way and meets what that sector holds. For
``"sectors+stay"`` action q stands still, and its score is the totals alone.
With ``"sectors"`` there is no action q.

:data:`PARAMS` names the 20 weights in the order of a parameter vector;
:data:`DEFAULTS` is a hand-set starting point (not searched).

>>> import numpy as np
>>> rule = RulePolicy(DEFAULTS, 8, "sectors+goal", "paper")
>>> obs = np.zeros(16, np.float32)
>>> obs[8 + 2] = 2.0  # two mates in the ring, sector 2
>>> rule(obs), rule.act(np.stack([obs, obs])).tolist()
(2, [2, 2])
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from segswarm.actions import ACTION_SETS, action_count, sector_directions
from segswarm.config import OBSERVATIONS, SegregationConfig


class Param(NamedTuple):
    """One weight of the family: its name, hand-set default and meaning."""

    name: str
    default: float
    doc: str


#: The family's parameters, in parameter-vector order (module doc).
PARAMS: tuple[Param, ...] = (
    Param("own1", -2.0, "mates in the disc σ1, sector a"),
    Param("own1_adj", -0.5, "mates in σ1, sectors a ± 1"),
    Param("oth1", -4.0, "other-group robots in σ1, sector a"),
    Param("oth1_adj", -1.0, "other-group robots in σ1, sectors a ± 1"),
    Param("own2", 0.5, "mates in the ring σ2, sector a"),
    Param("own2_adj", 0.25, "mates in σ2, sectors a ± 1"),
    Param("oth2", -0.5, "other-group robots in σ2, sector a"),
    Param("oth2_adj", -0.25, "other-group robots in σ2, sectors a ± 1"),
    Param("mass", 0.5, "cosine to the sensed mates' mass"),
    Param("rejoin", 1.0, "cosine to the mates' mass while σ1 holds no mate"),
    Param("slide", 0.0, "1 - cos² to the mates' mass: along the group"),
    Param("away", 0.5, "cosine away from the sensed other-group robots"),
    Param("goal", 1.0, "cosine to the observed goal direction"),
    Param("obst", -6.0, "squared obstacle closeness, sector a"),
    Param("obst_adj", -2.0, "squared obstacle closeness, sectors a ± 1"),
    Param("x_bias", 0.5, "action q (goal move or stay): constant"),
    Param("x_own1", -0.5, "action q: total mates in σ1"),
    Param("x_oth1", -1.0, "action q: total other-group robots in σ1"),
    Param("x_own2", 0.0, "action q: total mates in σ2"),
    Param("x_oth2", -0.2, "action q: total other-group robots in σ2"),
)

#: Parameter names, in vector order.
PARAM_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMS)

#: The hand-set starting point (a vector in :data:`PARAM_NAMES` order).
DEFAULTS: np.ndarray = np.array([p.default for p in PARAMS])

_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}


def as_vector(params: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
    """A parameter vector (float64, :data:`PARAM_NAMES` order) from either form.

    Args:
        params: A sequence of ``len(PARAMS)`` numbers, or a mapping holding
            every name of :data:`PARAM_NAMES` (and no other).

    Raises:
        ValueError: Wrong length, unknown or missing names, or a non-finite value.
    """
    if isinstance(params, Mapping):
        unknown = sorted(set(params) - set(PARAM_NAMES))
        missing = [n for n in PARAM_NAMES if n not in params]
        if unknown or missing:
            raise ValueError(
                f"params must name exactly {PARAM_NAMES}: "
                f"unknown {unknown}, missing {missing}"
            )
        vec = np.array([float(params[n]) for n in PARAM_NAMES])
    else:
        vec = np.asarray(params, dtype=np.float64).reshape(-1)
        if vec.shape != (len(PARAMS),):
            raise ValueError(
                f"params must hold {len(PARAMS)} numbers ({PARAM_NAMES}): "
                f"got {vec.size}"
            )
    if not np.isfinite(vec).all():
        raise ValueError("params must be finite")
    return vec


def as_mapping(params: Sequence[float] | np.ndarray) -> dict[str, float]:
    """The vector ``params`` as ``{name: value}`` (for JSON and reports)."""
    return dict(zip(PARAM_NAMES, (float(v) for v in as_vector(params)), strict=True))


class RulePolicy:
    """One rule of the family: observation -> action, batched.

    Args:
        params: The weights, a vector in :data:`PARAM_NAMES` order or a mapping
            (:func:`as_vector`).
        n_sectors: q, the sectors of each sensing region.
        action_set: The env's ``action_set`` (``"sectors+goal"``,
            ``"sectors"`` or ``"sectors+stay"``).
        observation: The env's ``observation`` (``"paper"``, ``"paper+goal"``,
            either with ``"+obstacles"``).

    Attributes:
        params: The weight vector (a copy).
        q: The number of sectors.
        n_actions: The size of the action set.
        obs_size: The observation length this rule reads.
    """

    def __init__(
        self,
        params: Sequence[float] | Mapping[str, float] | np.ndarray,
        n_sectors: int = 8,
        action_set: str = "sectors+goal",
        observation: str = "paper",
    ) -> None:
        if action_set not in ACTION_SETS:
            raise ValueError(f"action_set must be one of {ACTION_SETS}: {action_set!r}")
        if observation not in OBSERVATIONS:
            raise ValueError(
                f"observation must be one of {OBSERVATIONS}: {observation!r}"
            )
        if isinstance(n_sectors, bool) or int(n_sectors) != n_sectors or n_sectors < 2:
            raise ValueError(f"n_sectors must be an int >= 2: got {n_sectors!r}")
        self.params = as_vector(params).copy()
        self.q = q = int(n_sectors)
        self.action_set = action_set
        self.observation = observation
        self.n_actions = action_count(q, action_set)
        self._has_goal = "+goal" in observation
        self._has_obstacles = observation.endswith("+obstacles")
        self.obs_size = 2 * q + (3 if self._has_goal else 0)
        self.obs_size += q if self._has_obstacles else 0
        self._units = sector_directions(q)  # (q, 2): action a's direction

    @classmethod
    def for_config(
        cls,
        params: Sequence[float] | Mapping[str, float] | np.ndarray,
        config: SegregationConfig,
    ) -> RulePolicy:
        """The rule with ``config``'s sectors, action set and observation."""
        return cls(params, config.n_sectors, config.action_set, config.observation)

    def __call__(self, obs: np.ndarray) -> int:
        """The action for one observation (the row of :meth:`act`)."""
        return int(self.act(np.asarray(obs)[None, :])[0])

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(n,) int64 actions for (n, d) observations, row by row the same rule."""
        scores = self.scores(obs)
        # Rounded so that mirror-image sectors tie exactly: the lowest index wins.
        return np.argmax(np.round(scores, 9), axis=1).astype(np.int64)

    def scores(self, obs: np.ndarray) -> np.ndarray:
        """(n, n_actions) each action's score (module doc) for (n, d) observations.

        Raises:
            ValueError: ``obs`` is not (n, obs_size).
        """
        o = np.asarray(obs, dtype=np.float64)
        if o.ndim != 2 or o.shape[1] != self.obs_size:
            raise ValueError(
                f"observations must have shape (n, {self.obs_size}) for "
                f"observation={self.observation!r}, q={self.q}: got {o.shape}"
            )
        w = self.params
        q, units = self.q, self._units
        s1, s2 = o[:, :q], o[:, q : 2 * q]
        p1, n1 = np.maximum(s1, 0.0), np.maximum(-s1, 0.0)
        p2, n2 = np.maximum(s2, 0.0), np.maximum(-s2, 0.0)

        def term(name: str, x: np.ndarray) -> np.ndarray:
            return w[_INDEX[name]] * x

        sector = (
            term("own1", p1)
            + term("own1_adj", _adj(p1))
            + term("oth1", n1)
            + term("oth1_adj", _adj(n1))
            + term("own2", p2)
            + term("own2_adj", _adj(p2))
            + term("oth2", n2)
            + term("oth2_adj", _adj(n2))
        )
        mass_cos = _cosines(p1 + p2, units)
        sector += term("mass", mass_cos)
        inside = (p1 > 0).any(axis=1, keepdims=True)
        sector += term("rejoin", np.where(inside, 0.0, mass_cos))
        sensed_mate = ((p1 + p2) > 0).any(axis=1, keepdims=True)
        sector += term("slide", np.where(sensed_mate, 1.0 - mass_cos**2, 0.0))
        sector += term("away", -_cosines(n1 + n2, units))
        goal_unit = None
        if self._has_goal:
            goal_unit = o[:, 2 * q : 2 * q + 2]
            sector += term("goal", goal_unit @ units.T)
        if self._has_obstacles:
            close = (1.0 - np.clip(o[:, -q:], 0.0, 1.0)) ** 2
            sector += term("obst", close) + term("obst_adj", _adj(close))
        if self.action_set == "sectors":
            return sector
        extra = (
            w[_INDEX["x_bias"]]
            + term("x_own1", p1.sum(axis=1))
            + term("x_oth1", n1.sum(axis=1))
            + term("x_own2", p2.sum(axis=1))
            + term("x_oth2", n2.sum(axis=1))
        )
        if self.action_set == "sectors+goal" and goal_unit is not None:
            # The goal move meets what the sector nearest its heading holds.
            toward = np.argmax(np.round(goal_unit @ units.T, 9), axis=1)
            extra = extra + sector[np.arange(len(o)), toward]
        return np.concatenate([sector, extra[:, None]], axis=1)


def _adj(x: np.ndarray) -> np.ndarray:
    """(n, q) each sector's two neighbours' values added (sectors wrap around)."""
    return np.roll(x, 1, axis=1) + np.roll(x, -1, axis=1)


def _cosines(weights: np.ndarray, units: np.ndarray) -> np.ndarray:
    """(n, q) cosine between each sector and ``Σ_j weights_j u_j`` (0 if it is 0)."""
    vec = weights @ units  # (n, 2)
    norm = np.hypot(vec[:, 0], vec[:, 1])
    # A tiny resultant (mates balanced all round) has no direction worth following.
    safe = np.where(norm > 1e-9, norm, math.inf)
    cos: np.ndarray = (vec / safe[:, None]) @ units.T
    return cos


#: Earlier searches' rules per task, found on training episodes only (the
#: file says which): where a search starts with ``start="prior"``.
STARTS_FILE = Path(__file__).parent / "rule_starts.json"


def stored_rule(task: str, section: str = "tasks") -> np.ndarray | None:
    """The task's stored searched rule (:data:`STARTS_FILE`), or None.

    ``section`` ``"tasks"`` holds where searches start; ``"kickstart"`` adds
    rules stored for kickstarting only (a task whose floor searches started
    from the defaults keeps starting there, so its stored rows stay
    reproducible): :func:`kickstart_rule` reads both.
    """
    prior = json.loads(STARTS_FILE.read_text()).get(section, {}).get(task)
    return None if prior is None else np.asarray(prior["vector"], dtype=np.float64)


def kickstart_rule(task: str) -> np.ndarray | None:
    """The rule a kickstarted learner starts from: the search prior, else a kept one."""
    prior = stored_rule(task)
    return stored_rule(task, "kickstart") if prior is None else prior


def start_vector(task: str, start: str) -> np.ndarray:
    """Where a search on ``task`` starts: a prior rule, else the family's defaults."""
    prior = stored_rule(task) if start == "prior" else None
    return np.asarray(DEFAULTS if prior is None else prior, dtype=np.float64)


__all__ = [
    "DEFAULTS",
    "PARAMS",
    "PARAM_NAMES",
    "STARTS_FILE",
    "Param",
    "RulePolicy",
    "as_mapping",
    "as_vector",
    "kickstart_rule",
    "start_vector",
    "stored_rule",
]
