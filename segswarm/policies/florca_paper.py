"""FL-ORCA's ``variant="paper"``: the paper's flocking rules, as one function.

Each robot reads its neighbours' ``free_view`` and ``follower`` flags from the
previous control step (a synchronous update, order-independent), so the
function takes last step's flags and returns this step's. The rules are listed
in :mod:`segswarm.policies.florca`, their weights are fields of
:class:`~segswarm.policies.florca.FLOrcaConfig`; ``docs/policies.md`` has both.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from segswarm.policies.base import (
    SwarmView,
    arrival_velocity,
    clip_norm,
    flock_neighbors,
    goal_directions,
)
from segswarm.policies.florca_paper_kernel import WEIGHTS, paper_directions

if TYPE_CHECKING:  # the config's module imports this one
    from segswarm.policies.florca import FLOrcaConfig


def paper_preferred(
    view: SwarmView,
    cfg: FLOrcaConfig,
    last_free_view: np.ndarray,
    last_follower: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 2) preferred velocities, and this step's ``free_view`` and ``follower``.

    The compiled kernel (:func:`~segswarm.policies.florca_paper_kernel.
    paper_directions`); bit for bit :func:`paper_preferred_reference`.

    Args:
        view: The swarm at this step.
        cfg: The weights, radii and angles (the ``variant="paper"`` fields).
        last_free_view: (n,) bool, each robot's ``free_view`` flag last step.
        last_follower: (n,) bool, each robot's ``follower`` flag last step.
    """
    n = view.positions.shape[0]
    knn = np.ascontiguousarray(flock_neighbors(view), dtype=np.int64)
    ghat, gdist = goal_directions(view)
    noise = 1.0 + cfg.sep_noise * view.rng.uniform(size=n)
    cones, weights = _kernel_constants(cfg, float(view.r2))
    direction, free_view, follower = paper_directions(
        knn,
        np.ascontiguousarray(view.positions, dtype=np.float64),
        np.ascontiguousarray(view.velocities, dtype=np.float64),
        np.ascontiguousarray(view.groups, dtype=np.int64),
        np.ascontiguousarray(view.goals, dtype=np.float64),
        np.ascontiguousarray(ghat, dtype=np.float64),
        np.ascontiguousarray(noise, dtype=np.float64),
        np.ascontiguousarray(last_free_view, dtype=np.bool_),
        np.ascontiguousarray(last_follower, dtype=np.bool_),
        cones,
        weights,
    )
    arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
    pref = arrival_velocity(
        direction, ghat, gdist, view.robot_speeds * cfg.speed_factor, arrive
    )
    return pref, free_view, follower


@functools.lru_cache(maxsize=64)
def _kernel_constants(cfg: FLOrcaConfig, r2: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's cone cosines and radii, and its weights, once per config.

    Read-only arrays: every step of every episode with this config shares them.
    """
    d_view = cfg.d_view if cfg.d_view is not None else r2
    cones = np.array(
        [
            math.cos(math.radians(cfg.sep_angle)),
            cfg.d_sep,
            math.cos(math.radians(cfg.ahead_angle)),
            cfg.d_ahead,
            math.cos(math.radians(cfg.view_angle)),
            d_view,
        ]
    )
    weights = np.array([float(getattr(cfg, name)) for name in WEIGHTS])
    cones.flags.writeable = weights.flags.writeable = False
    return cones, weights


def paper_preferred_reference(
    view: SwarmView,
    cfg: FLOrcaConfig,
    last_free_view: np.ndarray,
    last_follower: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`paper_preferred` in whole-array numpy: the readable reference.

    Args:
        view: The swarm at this step.
        cfg: The weights, radii and angles (the ``variant="paper"`` fields).
        last_free_view: (n,) bool, each robot's ``free_view`` flag last step.
        last_follower: (n,) bool, each robot's ``follower`` flag last step.
    """
    n = view.positions.shape[0]
    knn = flock_neighbors(view)
    valid = knn >= 0
    nb = np.maximum(knn, 0)
    ghat, gdist = goal_directions(view)
    u = view.positions[nb] - view.positions[:, None, :]
    ud = np.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)
    cos = (u[..., 0] * ghat[:, None, 0] + u[..., 1] * ghat[:, None, 1]) / (
        np.maximum(ud, 1e-12)
    )
    own = valid & (view.groups[nb] == view.groups[:, None])
    other = valid & ~own
    n_own = own.sum(axis=1)

    def ahead(deg: float) -> np.ndarray:
        return cos > math.cos(math.radians(deg))

    c = clip_norm((u * own[..., None]).sum(1) / np.maximum(n_own, 1)[:, None])
    a = clip_norm(
        (view.velocities[nb] * own[..., None]).sum(1) / np.maximum(n_own, 1)[:, None]
    )
    sep = other & ahead(cfg.sep_angle) & (ud < cfg.d_sep)
    s = -(u * sep[..., None]).sum(1) / (sep.sum(1) + 1)[:, None]
    noise = 1.0 + cfg.sep_noise * view.rng.uniform(size=n)
    s = clip_norm(s * np.asarray(noise)[:, None])
    g = clip_norm(ghat)
    gperp = np.stack([g[:, 1], -g[:, 0]], axis=1)

    other_ahead = (other & ahead(cfg.ahead_angle) & (ud < cfg.d_ahead)).any(1)
    d_view = cfg.d_view if cfg.d_view is not None else view.r2
    free_view = ~(valid & ahead(cfg.view_angle) & (ud < d_view)).any(1)
    # Followable mates: own-group neighbours that led or followed last step.
    lead_ok = own & (last_free_view[nb] | last_follower[nb])
    follower = ~free_view & lead_ok.any(1)
    mate_goal_dist = np.where(
        lead_ok,
        np.linalg.norm(view.positions[nb] - view.goals[view.groups][:, None], axis=-1),
        np.inf,
    )
    leader = nb[np.arange(n), np.argmin(mate_goal_dist, axis=1)]
    to_leader = view.positions[leader] - view.positions
    other_near = other.any(1)
    turn_right = ~free_view & ~follower & other_near

    def mix(*terms: tuple[float, np.ndarray]) -> np.ndarray:
        out = np.zeros((n, 2))
        for w, t in terms:
            if w:
                out = out + w * t
        return out

    k = cfg
    cases = [
        (
            other_ahead & free_view,
            mix(
                (k.oa_free_c, c),
                (k.oa_free_s, s),
                (k.oa_free_a, a),
                (k.oa_free_g, g),
            ),
        ),
        (
            other_ahead & follower,
            mix((k.oa_follow_c, c), (k.oa_follow_s, s), (k.oa_follow_l, to_leader)),
        ),
        (
            other_ahead & turn_right,
            mix(
                (k.oa_right_c, c),
                (k.oa_right_s, s),
                (k.oa_right_a, a),
                (k.oa_right_r, gperp),
            ),
        ),
        (other_ahead, mix((k.oa_else_c, c), (k.oa_else_s, s), (k.oa_else_a, a))),
        (
            turn_right,
            mix(
                (k.cl_right_g, g),
                (k.cl_right_c, c),
                (k.cl_right_a, a),
                (k.cl_right_r, gperp),
            ),
        ),
        (
            follower,
            mix((k.cl_follow_g, g), (k.cl_follow_c, c), (k.cl_follow_l, to_leader)),
        ),
        (
            np.ones(n, dtype=bool),
            mix((k.cl_else_g, g), (k.cl_else_c, c), (k.cl_else_a, a)),
        ),
    ]
    conds = [cond for cond, _ in cases]
    choices = [val for _, val in cases]
    idx = np.argmax(np.stack(conds, axis=0), axis=0)
    direction = np.stack(choices, axis=0)[idx, np.arange(n)]
    arrive = cfg.arrival_radius if cfg.arrival_radius is not None else view.r1
    pref = arrival_velocity(
        direction, ghat, gdist, view.robot_speeds * cfg.speed_factor, arrive
    )
    return pref, free_view, follower
