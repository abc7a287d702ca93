"""Compiled (numba) FL-ORCA paper rules: the same arithmetic as the numpy reference.

:func:`paper_directions` computes, robot by robot, what
:func:`segswarm.policies.florca_paper.paper_preferred_reference` computes with
whole-array numpy: the flocking terms, the flags and the chosen rule's mixed
direction. Every sum runs in the reference's order (from 0.0, neighbour by
neighbour, masked entries included as signed zeros), so the two agree bit for
bit (tested on recorded episodes); the random separation noise and the arrival
scaling stay outside, in the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _clip(x: float, y: float) -> tuple[float, float]:
    """``clip_norm`` of one vector to norm 1 (zero stays zero)."""
    norm = math.sqrt(x * x + y * y)
    if norm > 1.0:
        scale = 1.0 / max(norm, 1e-300)
        return x * scale, y * scale
    return x * 1.0, y * 1.0


@njit(cache=True)
def paper_directions(
    knn: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    groups: np.ndarray,
    goals: np.ndarray,
    ghat: np.ndarray,
    noise: np.ndarray,
    last_free_view: np.ndarray,
    last_follower: np.ndarray,
    cones: np.ndarray,
    w: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 2) directions of the chosen rules, ``free_view``, ``follower``.

    Args:
        knn: (n, k) flocking neighbours, -1 where ignored.
        pos: (n, 2) positions.
        vel: (n, 2) velocities.
        groups: (n,) group of each robot.
        goals: (m, 2) group goals.
        ghat: (n, 2) unit goal directions.
        noise: (n,) separation factors 1 + sep_noise * U(0, 1).
        last_free_view: (n,) last step's ``free_view`` flags.
        last_follower: (n,) last step's ``follower`` flags.
        cones: cos(sep_angle), d_sep, cos(ahead_angle), d_ahead,
            cos(view_angle), d_view.
        w: the 24 rule weights, in :data:`WEIGHTS` order.
    """
    n, k = knn.shape
    out = np.empty((n, 2))
    free_view = np.empty(n, dtype=np.bool_)
    follower = np.empty(n, dtype=np.bool_)
    cos_sep, d_sep, cos_ahead, d_ahead, cos_view, d_view = (
        cones[0], cones[1], cones[2], cones[3], cones[4], cones[5],
    )  # fmt: skip
    for i in range(n):
        px, py = pos[i, 0], pos[i, 1]
        gx, gy = ghat[i, 0], ghat[i, 1]
        gi = groups[i]
        cx = cy = ax = ay = sx = sy = 0.0
        n_own = 0
        n_sep = 0
        other_ahead = False
        blocked = False
        lead_any = False
        other_near = False
        best = math.inf
        leader = -1
        for j in range(k):
            valid = knn[i, j] >= 0
            nb = knn[i, j] if valid else 0
            ux, uy = pos[nb, 0] - px, pos[nb, 1] - py
            ud = math.sqrt(ux * ux + uy * uy)
            cos = (ux * gx + uy * gy) / max(ud, 1e-12)
            own = valid and groups[nb] == gi
            other = valid and not own
            fo = 1.0 if own else 0.0
            cx += ux * fo
            cy += uy * fo
            ax += vel[nb, 0] * fo
            ay += vel[nb, 1] * fo
            if own:
                n_own += 1
            sep = other and cos > cos_sep and ud < d_sep
            fs = 1.0 if sep else 0.0
            sx += ux * fs
            sy += uy * fs
            if sep:
                n_sep += 1
            if other and cos > cos_ahead and ud < d_ahead:
                other_ahead = True
            if valid and cos > cos_view and ud < d_view:
                blocked = True
            if other:
                other_near = True
            lead_ok = own and (last_free_view[nb] or last_follower[nb])
            if lead_ok:
                lead_any = True
            if lead_ok:
                dx = pos[nb, 0] - goals[gi, 0]
                dy = pos[nb, 1] - goals[gi, 1]
                d = math.sqrt(dx * dx + dy * dy)
            else:
                d = math.inf
            if leader < 0 or d < best:
                best, leader = d, j
        div = float(max(n_own, 1))
        cx, cy = _clip(cx / div, cy / div)
        ax, ay = _clip(ax / div, ay / div)
        sd = float(n_sep + 1)
        sx, sy = -sx / sd, -sy / sd
        sx, sy = _clip(sx * noise[i], sy * noise[i])
        g0, g1 = _clip(gx, gy)
        rx, ry = g1, -g0
        lead = knn[i, leader] if knn[i, leader] >= 0 else 0
        lx, ly = pos[lead, 0] - px, pos[lead, 1] - py
        fv = not blocked
        fol = (not fv) and lead_any
        right = (not fv) and (not fol) and other_near
        free_view[i] = fv
        follower[i] = fol
        # The chosen rule: its terms (c, s, a, g, l, r) and their weights.
        if other_ahead and fv:
            terms = ((w[0], cx, cy), (w[1], sx, sy), (w[2], ax, ay), (w[3], g0, g1))
        elif other_ahead and fol:
            terms = ((w[4], cx, cy), (w[5], sx, sy), (w[6], lx, ly), (0.0, 0.0, 0.0))
        elif other_ahead and right:
            terms = ((w[7], cx, cy), (w[8], sx, sy), (w[9], ax, ay), (w[10], rx, ry))
        elif other_ahead:
            terms = ((w[11], cx, cy), (w[12], sx, sy), (w[13], ax, ay), (0.0, 0.0, 0.0))
        elif right:
            terms = ((w[14], g0, g1), (w[15], cx, cy), (w[16], ax, ay), (w[17], rx, ry))
        elif fol:
            terms = ((w[18], g0, g1), (w[19], cx, cy), (w[20], lx, ly), (0.0, 0.0, 0.0))
        else:
            terms = ((w[21], g0, g1), (w[22], cx, cy), (w[23], ax, ay), (0.0, 0.0, 0.0))
        ox = oy = 0.0
        for wt, tx, ty in terms:
            if wt != 0.0:
                ox = ox + wt * tx
                oy = oy + wt * ty
        out[i, 0], out[i, 1] = ox, oy
    return out, free_view, follower


#: The rule weights of :class:`~segswarm.policies.florca.FLOrcaConfig`, in the
#: order :func:`paper_directions` reads them.
WEIGHTS = (
    "oa_free_c", "oa_free_s", "oa_free_a", "oa_free_g",
    "oa_follow_c", "oa_follow_s", "oa_follow_l",
    "oa_right_c", "oa_right_s", "oa_right_a", "oa_right_r",
    "oa_else_c", "oa_else_s", "oa_else_a",
    "cl_right_g", "cl_right_c", "cl_right_a", "cl_right_r",
    "cl_follow_g", "cl_follow_c", "cl_follow_l",
    "cl_else_g", "cl_else_c", "cl_else_a",
)  # fmt: skip
