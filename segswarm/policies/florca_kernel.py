"""Compiled (numba) FL-ORCA, segswarm variant, in the open: the numpy rule's arithmetic.

:func:`segswarm_preferred` computes, in one call, what
:meth:`segswarm.policies.florca.FLOrcaPolicy._segswarm_reference` computes with
whole-array numpy on a map without obstacles: goal directions, the neighbour
sums, the group quantities (weighted centroid, mean repulsion, the share of
members flagged last step), the veered heading, the mixed direction and the
arrival scaling. Every sum runs in the reference's order (group sums robot by
robot from 0.0, as ``np.bincount`` adds them) and every product and quotient is
the reference's, so the two agree bit for bit (tested on random scenes and on
the recorded golden episodes). On a map the reference runs (routes, detours).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def neighbour_terms(
    pos: np.ndarray,
    vel: np.ndarray,
    grp: np.ndarray,
    knn: np.ndarray,
    ghat: np.ndarray,
    repulsion_radius: float,
    conflict_radius: float,
    cos_conflict: float,
    conflict_speed: float,
    cos_same_way: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-robot sums over the k nearest neighbours (the O(n k) part of the rule).

    Returns the mean own-group velocity, the raw repulsion
    ``-Σ e_ij (1 - ‖u_j‖ / repulsion_radius)`` from other-group robots within
    ``repulsion_radius``, and the conflict flag (an other-group robot closer than
    ``conflict_radius``, ahead within the cone, not travelling along ĝ at
    ``conflict_speed`` or more, and whose own ĝ is not within the same-way
    cone of ours: ``ĝ_j · ĝ_i <= cos_same_way``; above 1 the cone is empty).
    """
    n, k = knn.shape
    a = np.zeros((n, 2))
    q = np.zeros((n, 2))
    conflict = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        n_own = 0
        gx, gy = ghat[i, 0], ghat[i, 1]
        for c in range(k):
            j = knn[i, c]
            if j < 0:
                continue
            if grp[j] == grp[i]:
                a[i, 0] += vel[j, 0]
                a[i, 1] += vel[j, 1]
                n_own += 1
                continue
            ux = pos[j, 0] - pos[i, 0]
            uy = pos[j, 1] - pos[i, 1]
            ud = math.sqrt(ux * ux + uy * uy)
            inv = 1.0 / max(ud, 1e-12)
            ex, ey = ux * inv, uy * inv
            if ud < repulsion_radius:
                fall = 1.0 - ud / repulsion_radius
                q[i, 0] -= ex * fall
                q[i, 1] -= ey * fall
            if (
                ud < conflict_radius
                and ex * gx + ey * gy > cos_conflict
                and vel[j, 0] * gx + vel[j, 1] * gy < conflict_speed
                and ghat[j, 0] * gx + ghat[j, 1] * gy <= cos_same_way
            ):
                conflict[i] = True
        if n_own:
            a[i, 0] /= n_own
            a[i, 1] /= n_own
    return a, q, conflict


@njit(cache=True, inline="always")
def _clip(x: float, y: float, max_norm: float) -> tuple[float, float]:
    """``clip_norm`` of one vector (zero stays zero), as the reference scales it."""
    norm = math.sqrt(x * x + y * y)
    scale = max_norm / max(norm, 1e-300) if norm > max_norm else 1.0
    return x * scale, y * scale


@njit(cache=True)
def segswarm_preferred(
    pos: np.ndarray,
    vel: np.ndarray,
    grp: np.ndarray,
    goals: np.ndarray,
    knn: np.ndarray,
    member: np.ndarray,
    last_conflict: np.ndarray,
    speed: np.ndarray,
    params: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) preferred velocities and (n,) this step's conflict flags.

    Args:
        pos: (n, 2) positions.
        vel: (n, 2) velocities.
        grp: (n,) group of each robot.
        goals: (m, 2) each group's goal.
        knn: (n, k) the flocking neighbours (-1 padded).
        member: (n,) 1.0 for the robots in their group's shared quantities.
        last_conflict: (n,) last step's conflict flags.
        speed: (n,) each robot's preferred speed (speed limit x speed factor).
        params: the rule's constants, in :data:`PARAMS` order.
    """
    (
        repulsion_radius,
        conflict_radius,
        cos_conflict,
        conflict_speed,
        cohesion_slack,
        cohesion_scale,
        cohesion_max,
        neg_veer,
        veer_full,
        group_cohesion,
        alignment,
        repulsion,
        group_repulsion,
        arrive,
    ) = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
        params[7],
        params[8],
        params[9],
        params[10],
        params[11],
        params[12],
        params[13],
    )
    n, m = pos.shape[0], goals.shape[0]
    ghat = np.empty((n, 2))
    gdist = np.empty(n)
    for i in range(n):
        tx = goals[grp[i], 0] - pos[i, 0]
        ty = goals[grp[i], 1] - pos[i, 1]
        d = math.sqrt(tx * tx + ty * ty)
        gdist[i] = d
        ghat[i, 0] = tx / max(d, 1e-12)
        ghat[i, 1] = ty / max(d, 1e-12)
    # No neighbour is exempt from conflicts in the open (the same-way cone is
    # empty: a cosine above 1).
    a_raw, q_raw, conflict = neighbour_terms(
        pos,
        vel,
        grp,
        knn,
        ghat,
        repulsion_radius,
        conflict_radius,
        cos_conflict,
        conflict_speed,
        2.0,
    )
    # Shares: the members, or every robot of a group without members.
    has = np.zeros(m)
    for i in range(n):
        has[grp[i]] += member[i]
    share = np.empty(n)
    for i in range(n):
        share[i] = member[i] if has[grp[i]] > 0 else 1.0
    totals = np.zeros(m)
    cx = np.zeros(m)
    cy = np.zeros(m)
    flagged = np.zeros(m)
    for i in range(n):
        g = grp[i]
        totals[g] += share[i]
        cx[g] += pos[i, 0] * share[i]
        cy[g] += pos[i, 1] * share[i]
        flagged[g] += share[i] * (1.0 if last_conflict[i] else 0.0)
    for g in range(m):
        totals[g] = max(totals[g], 1e-12)
        cx[g] = cx[g] / totals[g]
        cy[g] = cy[g] / totals[g]
    # Repulsion clipped, then its group mean.
    q = np.empty((n, 2))
    qx = np.zeros(m)
    qy = np.zeros(m)
    for i in range(n):
        q[i, 0], q[i, 1] = _clip(q_raw[i, 0], q_raw[i, 1], 1.0)
        qx[grp[i]] += q[i, 0] * share[i]
        qy[grp[i]] += q[i, 1] * share[i]
    # Each group's heading: to its goal from its centroid, veered right by
    # the share of members flagged at the last step.
    hx = np.empty(m)
    hy = np.empty(m)
    for g in range(m):
        qx[g] = qx[g] / totals[g]
        qy[g] = qy[g] / totals[g]
        phi = neg_veer * min(1.0, flagged[g] / totals[g] / veer_full)
        cph, sph = math.cos(phi), math.sin(phi)
        tx = goals[g, 0] - cx[g]
        ty = goals[g, 1] - cy[g]
        norm = max(math.sqrt(tx * tx + ty * ty), 1e-12)
        ux, uy = tx / norm, ty / norm
        hx[g] = cph * ux - sph * uy
        hy[g] = sph * ux + cph * uy
    out = np.empty((n, 2))
    for i in range(n):
        g = grp[i]
        ox = cx[g] - pos[i, 0]
        oy = cy[g] - pos[i, 1]
        if cohesion_slack > 0:
            dist = math.sqrt(ox * ox + oy * oy)
            slack = cohesion_slack * math.sqrt(totals[g])
            f = max(dist - slack, 0.0) / max(dist, 1e-12)
            ox, oy = ox * f, oy * f
        gx, gy = _clip(ox / cohesion_scale, oy / cohesion_scale, cohesion_max)
        ax, ay = _clip(a_raw[i, 0], a_raw[i, 1], 1.0)
        dx = hx[g] + group_cohesion * gx
        dy = hy[g] + group_cohesion * gy
        dx = dx + alignment * ax
        dy = dy + alignment * ay
        dx = dx + repulsion * q[i, 0]
        dy = dy + repulsion * q[i, 1]
        dx = dx + group_repulsion * qx[g]
        dy = dy + group_repulsion * qy[g]
        if gdist[i] < arrive:
            s = speed[i] * gdist[i] / arrive
            out[i, 0] = ghat[i, 0] * s
            out[i, 1] = ghat[i, 1] * s
        else:
            vx, vy = _clip(dx, dy, 1.0)
            out[i, 0] = speed[i] * vx
            out[i, 1] = speed[i] * vy
    return out, conflict


#: The order of :func:`segswarm_preferred`'s ``params``.
PARAMS = (
    "repulsion_radius",
    "conflict_radius",
    "cos_conflict",
    "conflict_speed",
    "cohesion_slack",
    "cohesion_scale",
    "cohesion_max",
    "neg_veer",
    "veer_full",
    "group_cohesion",
    "alignment",
    "repulsion",
    "group_repulsion",
    "arrive",
)

__all__ = ["PARAMS", "neighbour_terms", "segswarm_preferred"]
