"""Compiled (numba) ORCA kernel: the same algorithm as :mod:`segswarm.policies.orca`.

The numpy solver in ``orca.py`` is the readable, documented reference; this
module runs the identical construction (half-planes with the same conventions,
incremental 2-D LP, minimax 3-D fallback) one robot at a time in compiled code,
which at 80 robots is about ten times faster than the vectorised numpy version
(the LP's inner loops are short and data-dependent, a poor fit for whole-array
numpy operations). The two are tested to agree. The tolerances (when two
lines are parallel, when two robots coincide) come in as arguments, from
:mod:`segswarm.policies.orca_common`, so both backends use the same ones.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@njit(cache=True)
def _lp1(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    line: int,
    radius: float,
    optx: float,
    opty: float,
    direction_opt: bool,
    res: np.ndarray,
    parallel_eps: float,
) -> bool:
    dot = px[line] * dx[line] + py[line] * dy[line]
    disc = dot * dot + radius * radius - (px[line] * px[line] + py[line] * py[line])
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(line):
        denom = _det(dx[line], dy[line], dx[i], dy[i])
        numer = _det(dx[i], dy[i], px[line] - px[i], py[line] - py[i])
        if abs(denom) <= parallel_eps:
            if numer < 0.0:
                return False
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if optx * dx[line] + opty * dy[line] > 0.0 else t_left
    else:
        t = dx[line] * (optx - px[line]) + dy[line] * (opty - py[line])
        t = min(max(t, t_left), t_right)
    res[0] = px[line] + t * dx[line]
    res[1] = py[line] + t * dy[line]
    return True


@njit(cache=True)
def _lp2(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    m: int,
    radius: float,
    optx: float,
    opty: float,
    direction_opt: bool,
    res: np.ndarray,
    parallel_eps: float,
) -> int:
    if direction_opt:
        res[0] = optx * radius
        res[1] = opty * radius
    else:
        nsq = optx * optx + opty * opty
        if nsq > radius * radius:
            s = radius / math.sqrt(nsq)
            res[0] = optx * s
            res[1] = opty * s
        else:
            res[0] = optx
            res[1] = opty
    tmp = np.empty(2)
    for i in range(m):
        if _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1]) > 0.0:
            tmp[0] = res[0]
            tmp[1] = res[1]
            if not _lp1(
                px, py, dx, dy, i, radius, optx, opty, direction_opt, res, parallel_eps
            ):
                res[0] = tmp[0]
                res[1] = tmp[1]
                return i
    return m


@njit(cache=True)
def _lp3(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    m: int,
    begin: int,
    radius: float,
    res: np.ndarray,
    parallel_eps: float,
) -> None:
    distance = 0.0
    qpx = np.empty(m)
    qpy = np.empty(m)
    qdx = np.empty(m)
    qdy = np.empty(m)
    tmp = np.empty(2)
    for i in range(begin, m):
        if _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1]) > distance:
            cnt = 0
            for j in range(i):
                denom = _det(dx[i], dy[i], dx[j], dy[j])
                if abs(denom) <= parallel_eps:
                    if dx[i] * dx[j] + dy[i] * dy[j] > 0.0:
                        continue
                    ptx = 0.5 * (px[i] + px[j])
                    pty = 0.5 * (py[i] + py[j])
                else:
                    t = _det(dx[j], dy[j], px[i] - px[j], py[i] - py[j]) / denom
                    ptx = px[i] + t * dx[i]
                    pty = py[i] + t * dy[i]
                ddx = dx[j] - dx[i]
                ddy = dy[j] - dy[i]
                norm = math.sqrt(ddx * ddx + ddy * ddy)
                qpx[cnt] = ptx
                qpy[cnt] = pty
                qdx[cnt] = ddx / norm
                qdy[cnt] = ddy / norm
                cnt += 1
            tmp[0] = res[0]
            tmp[1] = res[1]
            fail = _lp2(
                qpx, qpy, qdx, qdy, cnt, radius, -dy[i], dx[i], True, res, parallel_eps
            )
            if fail < cnt:
                res[0] = tmp[0]
                res[1] = tmp[1]
            distance = _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1])


@njit(cache=True)
def orca_kernel(
    pos: np.ndarray,
    vel: np.ndarray,
    pref: np.ndarray,
    nbrs: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    time_horizon: float,
    dt: float,
    resp: np.ndarray,
    parallel_eps: float,
    coincident_sq: float,
    coincident_sep: float,
    tiny: float,
    out: np.ndarray,
    onx: np.ndarray,
    ony: np.ndarray,
    ogap: np.ndarray,
    ovalid: np.ndarray,
    obstacle_horizon: float,
) -> None:
    """Fill ``out`` (n, 2) with every robot's ORCA velocity (see ``orca.py``).

    ``parallel_eps``, ``coincident_sq``, ``coincident_sep`` and ``tiny`` are
    the tolerances of :mod:`segswarm.policies.orca_common`. ``onx``, ``ony``,
    ``ogap`` and ``ovalid`` (n, K) are the robots' obstacle constraints (unit
    normal away from the obstacle, gap, validity), whose lines follow the
    neighbours' (:func:`segswarm.policies.orca.obstacle_half_planes`); K may
    be 0.
    """
    n, k = nbrs.shape
    ko = onx.shape[1]
    px = np.empty(k + ko)
    py = np.empty(k + ko)
    dx = np.empty(k + ko)
    dy = np.empty(k + ko)
    inv_tau_o = 1.0 / obstacle_horizon
    res = np.empty(2)
    inv_tau = 1.0 / time_horizon
    inv_dt = 1.0 / dt
    for i in range(n):
        m = 0
        for c in range(k):
            j = nbrs[i, c]
            if j < 0 or j == i:
                continue
            rpx = pos[j, 0] - pos[i, 0]
            rpy = pos[j, 1] - pos[i, 1]
            rvx = vel[i, 0] - vel[j, 0]
            rvy = vel[i, 1] - vel[j, 1]
            dsq = rpx * rpx + rpy * rpy
            if dsq < coincident_sq:
                rpx = coincident_sep if j > i else -coincident_sep
                rpy = 0.0
                dsq = rpx * rpx
            comb = radius[i] + radius[j]
            csq = comb * comb
            overlap = dsq <= csq
            inv = inv_dt if overlap else inv_tau
            wx = rvx - inv * rpx
            wy = rvy - inv * rpy
            wsq = wx * wx + wy * wy
            dot1 = wx * rpx + wy * rpy
            if overlap or (dot1 < 0.0 and dot1 * dot1 > csq * wsq):
                wl = math.sqrt(wsq)
                if wl < tiny:
                    dl = math.sqrt(dsq)
                    wx = -rpx / dl * tiny
                    wy = -rpy / dl * tiny
                    wl = tiny
                uwx = wx / max(wl, tiny)
                uwy = wy / max(wl, tiny)
                dx[m] = uwy
                dy[m] = -uwx
                sc = comb * inv - wl
                ux = sc * uwx
                uy = sc * uwy
            else:
                leg = math.sqrt(max(dsq - csq, 0.0))
                if rpx * wy - rpy * wx <= 0.0:
                    leg = -leg
                ldx = (rpx * leg - rpy * comb) / dsq
                ldy = (rpx * comb + rpy * leg) / dsq
                dot2 = rvx * ldx + rvy * ldy
                dx[m] = ldx
                dy[m] = ldy
                ux = dot2 * ldx - rvx
                uy = dot2 * ldy - rvy
            px[m] = vel[i, 0] + resp[i, c] * ux
            py[m] = vel[i, 1] + resp[i, c] * uy
            m += 1
        for c in range(ko):
            if not ovalid[i, c]:
                continue
            g = ogap[i, c]
            lim = -g * (inv_tau_o if g >= 0.0 else inv_dt)
            px[m] = lim * onx[i, c]
            py[m] = lim * ony[i, c]
            dx[m] = ony[i, c]
            dy[m] = -onx[i, c]
            m += 1
        vi = max_speed[i]
        fail = _lp2(
            px, py, dx, dy, m, vi, pref[i, 0], pref[i, 1], False, res, parallel_eps
        )
        if fail < m:
            _lp3(px, py, dx, dy, m, fail, vi, res, parallel_eps)
        out[i, 0] = res[0]
        out[i, 1] = res[1]
