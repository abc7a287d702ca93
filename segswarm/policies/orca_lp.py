"""The ORCA linear programs in numpy, batched over robots (line-major arrays).

The incremental 2-D LP (``linearProgram1/2`` of van den Berg et al.) and its
minimax 3-D fallback (``linearProgram3``), each as whole-array operations: the
only Python loops run over the line index. :mod:`segswarm.policies.orca` builds
the half-planes and documents the conventions; the compiled kernel
(:mod:`segswarm.policies.orca_kernel`) runs the same programs one robot at a
time.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from segswarm.policies.orca_common import PARALLEL_EPS, TINY

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

_TRIL_CACHE: dict[int, BoolArray] = {}


_PAIRS_CACHE: dict[int, tuple[IntArray, IntArray, IntArray]] = {}


def _pairs(m: int) -> tuple[IntArray, IntArray, IntArray]:
    """Return cached ``(i, j, starts)`` of all pairs ``j < i`` sorted by ``i``.

    ``starts[i - 1]`` is the offset of the pairs of line ``i`` (``i >= 1``).
    """
    cached = _PAIRS_CACHE.get(m)
    if cached is None:
        jj, ii = np.nonzero(_strict_upper(m))
        order = np.lexsort((jj, ii))
        ii, jj = ii[order], jj[order]
        starts = np.array([i * (i - 1) // 2 for i in range(1, m)], dtype=np.int64)
        cached = (ii.astype(np.int64), jj.astype(np.int64), starts)
        _PAIRS_CACHE[m] = cached
    return cached


def _strict_upper(m: int) -> BoolArray:
    """Return the cached ``(m, m)`` mask ``[j, i] = j < i``."""
    mask = _TRIL_CACHE.get(m)
    if mask is None:
        mask = np.tri(m, m, -1, dtype=bool).T.copy()
        _TRIL_CACHE[m] = mask
    return mask


def lp2(
    px: FloatArray,
    py: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    valid: BoolArray,
    optx: FloatArray,
    opty: FloatArray,
    r: FloatArray,
    direction_opt: bool,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Incremental 2-D LP (linearProgram1/2 of the paper), batched over rows.

    Line arrays are line-major, ``(m, N)`` (line index first, rows last).
    Lines are processed in order; whenever the current result violates line
    ``i``, it is replaced by the optimum of the 1-D LP on line ``i`` subject to
    lines ``0..i-1`` and the disc ``|v| <= r``.  That 1-D LP does not depend on
    the current result, so it is solved for every line at once as one
    ``(m, m, N)`` array operation (the paper's inner loop over ``j < i``); the
    sequential pass over ``i`` then only tests and selects.

    With ``direction_opt`` the objective is to go as far as possible along the
    unit vector ``opt``; otherwise to be as close as possible to ``opt``.

    Returns:
        ``(rx, ry, fail_at)``: the result and, per row, the index of the line at
        which the LP became infeasible (``m`` if it never did).  A failed row
        keeps the result it had before the failing line.
    """
    m, n_rows = px.shape
    # Disc: the 1-D interval [t_left, t_right] along each line.
    dot = px * dx + py * dy
    disc = dot * dot + r * r - (px * px + py * py)
    fail = disc < 0.0
    sq = np.sqrt(np.maximum(disc, 0.0))
    t_left = -dot - sq
    t_right = -dot + sq
    if m > 1:
        # All pairs j < i, grouped by i (segments start at i * (i - 1) / 2):
        # den = det(d_i, d_j), num = det(d_j, p_i - p_j).
        ii, jj, starts = _pairs(m)
        lines = np.stack([px, py, dx, dy])
        li = lines[:, ii]
        lj = lines[:, jj]
        pxi, pyi, dxi, dyi = li[0], li[1], li[2], li[3]
        pxj, pyj, dxj, dyj = lj[0], lj[1], lj[2], lj[3]
        den = dxi * dyj - dyi * dxj
        num = dxj * (pyi - pyj) - dyj * (pxi - pxj)
        pair_ok = valid[jj]
        parallel = np.abs(den) <= PARALLEL_EPS
        # Parallel line j: line i is either entirely permitted or excluded.
        bad = pair_ok & parallel & (num < 0.0)
        fail[1:] |= np.logical_or.reduceat(bad, starts, axis=0)
        t = num / np.where(parallel, 1.0, den)
        bound = pair_ok & ~parallel
        right = np.where(bound & (den > 0.0), t, np.inf)
        left = np.where(bound & (den < 0.0), t, -np.inf)
        t_right[1:] = np.minimum(t_right[1:], np.minimum.reduceat(right, starts, 0))
        t_left[1:] = np.maximum(t_left[1:], np.maximum.reduceat(left, starts, 0))
    fail |= t_left > t_right
    fail &= valid

    if direction_opt:
        tt = np.where(optx * dx + opty * dy > 0.0, t_right, t_left)
        rx = optx * r
        ry = opty * r
    else:
        tt = dx * (optx - px) + dy * (opty - py)
        tt = np.minimum(np.maximum(tt, t_left), t_right)
        norm_sq = optx * optx + opty * opty
        shrink = np.where(norm_sq > r * r, r / np.sqrt(np.maximum(norm_sq, TINY)), 1.0)
        rx = optx * shrink
        ry = opty * shrink
    cx = px + tt * dx
    cy = py + tt * dy

    # Invalid lines are never violated.
    threshold = np.where(valid, 0.0, np.inf)
    fail_rows: list[bool] = np.asarray(fail.any(axis=1)).tolist()
    fail_at = np.full(n_rows, m, dtype=np.int64)
    alive: BoolArray | None = None
    for i in range(m):
        viol = dx[i] * (py[i] - ry) - dy[i] * (px[i] - rx)
        upd = viol > threshold[i]
        if alive is not None:
            upd &= alive
        if fail_rows[i]:
            new_fail = upd & fail[i]
            if new_fail.any():
                fail_at[new_fail] = i
                alive = ~new_fail if alive is None else alive & ~new_fail
                upd &= ~new_fail
        rx = np.where(upd, cx[i], rx)
        ry = np.where(upd, cy[i], ry)
    return rx, ry, fail_at


def lp3(
    px: FloatArray,
    py: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    valid: BoolArray,
    begin: IntArray,
    rx: FloatArray,
    ry: FloatArray,
    r: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Minimax fallback (linearProgram3 of the paper), batched over rows.

    Minimises the largest violation ``det(d_l, p_l - v)`` over all lines within
    the disc ``|v| <= r``, as an incremental 3-D LP: lines ``begin..m-1`` are
    visited in order and, when line ``i`` is violated by more than the current
    minimax value, ``v`` is re-optimised on the plane "violation = violation of
    line i" by a directional 2-D LP over the lines ``j < i`` projected onto it
    (the bisectors of lines ``i`` and ``j``), maximising progress along the
    inward normal of line ``i``.  The projected LPs of all ``i`` are
    independent of the current point and are solved in one batch, and the
    sequential pass reduces to a selection (see below).  ``begin`` is the
    line at which each row's 2-D LP failed.  Line arrays are line-major
    ``(m, F)``.
    """
    m, n_rows = px.shape
    # Projected lines, layout (j, i, F): line j projected on the plane of i.
    dxj, dyj = dx[:, None, :], dy[:, None, :]
    pxj, pyj = px[:, None, :], py[:, None, :]
    den = dx * dyj - dy * dxj
    parallel = np.abs(den) <= PARALLEL_EPS
    same_dir = (dx * dxj + dy * dyj) > 0.0
    keep = _strict_upper(m)[:, :, None] & valid[:, None, :] & ~(parallel & same_dir)
    num = dxj * (py - pyj) - dyj * (px - pxj)
    t = num / np.where(parallel, 1.0, den)
    qx = np.where(parallel, 0.5 * (px + pxj), px + t * dx)
    qy = np.where(parallel, 0.5 * (py + pyj), py + t * dy)
    ex = dxj - dx
    ey = dyj - dy
    e_len = np.sqrt(ex * ex + ey * ey)
    inv_e = 1.0 / np.where(e_len > TINY, e_len, 1.0)
    ex *= inv_e
    ey *= inv_e

    # Only lines from ``begin`` on can be visited by the incremental 3-D LP, so
    # the projected LPs are solved for those (line, row) pairs only.
    need = (valid & (np.arange(m)[:, None] >= begin)).reshape(-1)
    sel = np.flatnonzero(need)
    size = m * n_rows
    sub_x = np.zeros(size)
    sub_y = np.zeros(size)
    sub_ok_flat = np.zeros(size, dtype=bool)
    gx, gy, g_fail = lp2(
        qx.reshape(m, size)[:, sel],
        qy.reshape(m, size)[:, sel],
        ex.reshape(m, size)[:, sel],
        ey.reshape(m, size)[:, sel],
        keep.reshape(m, size)[:, sel],
        -dy.reshape(size)[sel],
        dx.reshape(size)[sel],
        np.tile(r, m)[sel],
        True,
    )
    sub_x[sel] = gx
    sub_y[sel] = gy
    sub_ok_flat[sel] = g_fail >= m
    sub_x = sub_x.reshape(m, n_rows)
    sub_y = sub_y.reshape(m, n_rows)
    sub_ok = sub_ok_flat.reshape(m, n_rows)

    # The incremental 3-D LP visits the lines from ``begin`` and, whenever line
    # i is violated by more than the current minimax value, moves to R_i, the
    # minimax point of lines 0..i; its answer is the R_i it moved to last,
    # which is a minimiser of the largest violation over all lines.  As every
    # R_i is already known, that answer is selected directly: the candidate
    # (R_i of a valid line i >= begin whose projected LP succeeded, or the
    # incoming point) with the smallest largest violation.
    c = dx * py - dy * px  # det(d_l, p_l)
    viol = c[:, None, :] - (dx[:, None, :] * sub_y - dy[:, None, :] * sub_x)
    worst = np.maximum.reduce(np.where(valid[:, None, :], viol, -np.inf), axis=0)
    worst = np.where(sub_ok, worst, np.inf)
    best = np.argmin(worst, axis=0)
    cols = np.arange(n_rows)
    own = np.where(valid, c - (dx * ry - dy * rx), -np.inf).max(axis=0)
    better = worst[best, cols] < own
    rx = np.where(better, sub_x[best, cols], rx)
    ry = np.where(better, sub_y[best, cols], ry)
    return rx, ry


def solve_lp_xy(
    px: FloatArray,
    py: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    valid: BoolArray,
    pref: FloatArray,
    r: FloatArray,
) -> FloatArray:
    """Every row's ORCA LP on line-major ``(m, n)`` components; returns ``(n, 2)``.

    The 2-D LP first; rows where it is infeasible go through the minimax
    fallback (see :func:`segswarm.policies.orca.solve_lp`).
    """
    rx, ry, fail_at = lp2(px, py, dx, dy, valid, pref[:, 0], pref[:, 1], r, False)
    m = px.shape[0]
    failed = fail_at < m
    if failed.any():
        idx = np.flatnonzero(failed)
        fx, fy = lp3(
            px[:, idx], py[:, idx], dx[:, idx], dy[:, idx], valid[:, idx],
            fail_at[idx], rx[idx], ry[idx], r[idx],
        )  # fmt: skip
        rx = rx.copy()
        ry = ry.copy()
        rx[idx] = fx
        ry[idx] = fy
    out = np.empty((px.shape[1], 2))
    out[:, 0] = rx
    out[:, 1] = ry
    return out


__all__ = ["lp2", "lp3", "solve_lp_xy"]
