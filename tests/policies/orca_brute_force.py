"""Brute-force references for ORCA's linear program (tests of both backends).

:func:`bf_projection` is the exact closest feasible velocity (every KKT
candidate tried); :func:`bf_minimax` the least worst violation when none is
feasible, by ``scipy.optimize.linprog`` over a polygon of the speed disc.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog


def bf_projection(point, direction, pref, r):
    """Exact brute force: closest feasible point among all KKT candidates."""
    p, d = point, direction
    cands = [pref, pref * min(1.0, r / max(np.linalg.norm(pref), 1e-300))]
    for i in range(len(p)):
        cands.append(p[i] + d[i] * np.dot(pref - p[i], d[i]))
        b = np.dot(p[i], d[i])
        disc = b * b - np.dot(p[i], p[i]) + r * r
        if disc >= 0:
            for s in (-1, 1):
                cands.append(p[i] + d[i] * (-b + s * np.sqrt(disc)))
        for j in range(i):
            den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
            if abs(den) > 1e-12:
                rel = p[i] - p[j]
                t = (d[j, 0] * rel[1] - d[j, 1] * rel[0]) / den
                cands.append(p[i] + t * d[i])
    c = np.array(cands)
    viol = d[None, :, 0] * (p[None, :, 1] - c[:, None, 1]) - d[None, :, 1] * (
        p[None, :, 0] - c[:, None, 0]
    )
    ok = (viol.max(axis=1) <= 1e-9) & (np.linalg.norm(c, axis=1) <= r + 1e-9)
    if not ok.any():
        return None
    dist = np.linalg.norm(c[ok] - pref, axis=1)
    return c[ok][np.argmin(dist)]


def bf_minimax(point, direction, r, n_gon=256, inscribed=True):
    """min_v max_l det(d_l, p_l - v) over a polygonal disc, via linprog."""
    p, d = point, direction
    # det(d, p - v) <= t  <=>  d_y v_x - d_x v_y - t <= -(d_x p_y - d_y p_x)
    a_lines = np.stack([d[:, 1], -d[:, 0], -np.ones(len(d))], axis=1)
    b_lines = -(d[:, 0] * p[:, 1] - d[:, 1] * p[:, 0])
    th = 2 * np.pi * (np.arange(n_gon) + 0.5) / n_gon
    a_disc = np.stack([np.cos(th), np.sin(th), np.zeros(n_gon)], axis=1)
    rad = r * np.cos(np.pi / n_gon) if inscribed else r
    b_disc = np.full(n_gon, rad)
    res = linprog(
        c=[0.0, 0.0, 1.0],
        A_ub=np.concatenate([a_lines, a_disc]),
        b_ub=np.concatenate([b_lines, b_disc]),
        bounds=[(None, None)] * 3,
        method="highs",
    )
    assert res.status == 0
    return float(res.x[2])
