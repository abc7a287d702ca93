"""Vectorised ORCA (Optimal Reciprocal Collision Avoidance) in numpy.

ORCA (van den Berg, Guy, Lin and Manocha, "Reciprocal n-body collision
avoidance", ISRR 2011) lets every robot pick, independently and without
communication, a velocity that is collision-free for at least ``time_horizon``
seconds, provided every other robot does the same.  For each neighbour ``j``
robot ``i`` builds the *velocity obstacle* (the set of relative velocities that
lead to a collision within the time horizon), finds the smallest change ``u``
of the current relative velocity that leaves it, and takes its share
(``responsibility``, 1/2 for reciprocal avoidance) of that change.  This gives a
half-plane of permitted velocities per neighbour.  The new velocity is the one
closest to the preferred velocity inside the intersection of all half-planes
and the speed disc; if that intersection is empty, the velocity that minimises
the largest violation of any half-plane is used instead.

Everything here is vectorised over robots: the only Python loops run over the
constraint index (at most ``max_neighbors`` iterations), each iteration being an
array operation over all robots.

API:
    * :func:`orca_half_planes` -- the ORCA half-planes ``(point, direction,
      valid)`` of shape ``(n, k, 2)``, ``(n, k, 2)``, ``(n, k)``.
    * :func:`solve_lp` -- the per-robot 2-D linear program (incremental,
      exact, with the 3-D minimax fallback for infeasible constraint sets).
    * :func:`orca_velocities` -- both of the above: new velocities ``(n, 2)``.

Conventions:
    * A half-plane is a directed line through ``point`` with unit
      ``direction`` ``d``.  The permitted side is the LEFT of the line (the
      RVO2 convention): ``v`` is permitted iff ``det(d, point - v) <= 0``, with
      ``det(a, b) = a[0] * b[1] - a[1] * b[0]``.  ``det(d, point - v)`` is the
      signed *violation* (penetration depth) of ``v``.
    * ``responsibility[i, k]`` is the share of the avoidance manoeuvre robot
      ``i`` takes for neighbour ``neighbors[i, k]``: 0.5 when both robots run
      ORCA, 1.0 when the neighbour does not react (static obstacle, a learner,
      a human ...).  The half-plane point is ``v_i + responsibility * u``.
    * ``neighbors`` holds indices into ``positions``; ``-1`` is padding and a
      robot listed as its own neighbour is ignored.
    * Robots that already overlap (centre distance below the combined radius)
      get a constraint that separates them within one control period ``dt``
      (projection on the cut-off circle of radius ``combined_radius / dt``).
    * Coincident robots are given a deterministic separation direction: the
      robot with the smaller index moves towards ``-x``, the other towards
      ``+x`` (as if the neighbour with the larger index were a hair to the
      right).  No random numbers are used anywhere; no output is ever NaN.

Example:
    Two robots head-on; each deflects to its right and keeps its speed limit.

    >>> import numpy as np
    >>> from segswarm.policies.orca import orca_velocities
    >>> pos = np.array([[-2.0, 0.0], [2.0, 0.001]])
    >>> vel = np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> nbrs = np.array([[1], [0]])
    >>> v = orca_velocities(pos, vel, vel, nbrs, radius=0.15, max_speed=1.0,
    ...                     time_horizon=3.0, dt=0.1)
    >>> v.shape
    (2, 2)
    >>> bool(v[0, 1] < 0.0 < v[1, 1])  # robot 0 dodges down, robot 1 up
    True
    >>> bool(np.all(np.linalg.norm(v, axis=1) <= 1.0 + 1e-12))
    True
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["orca_half_planes", "orca_velocities", "solve_lp"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

#: |det(d_i, d_j)| at or below this treats two unit directions as parallel.
_PARALLEL_EPS = 1e-10
#: Squared centre distance below which two robots count as coincident.
_COINCIDENT_SQ = 1e-20
#: Substitute centre offset for coincident robots (along +-x).
_COINCIDENT_SEP = 1e-9
#: Norms below this are treated as zero.
_TINY = 1e-12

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


def _per_robot(value: float | npt.ArrayLike, n: int, name: str) -> FloatArray:
    """Broadcast a scalar or ``(n,)`` parameter to a float64 ``(n,)`` array."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},)")
    return arr


# --------------------------------------------------------------------------
# Half-planes
# --------------------------------------------------------------------------


def _half_planes_xy(
    positions: FloatArray,
    velocities: FloatArray,
    neighbors_t: IntArray,
    radius: float | FloatArray,
    time_horizon: float,
    dt: float,
    responsibility_t: FloatArray | float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """Component-wise ORCA half-planes in line-major layout.

    ``neighbors_t`` and ``responsibility_t`` (if an array) are ``(k, n)``, the
    transposes of the public ``(n, k)`` arrays; the returned ``(px, py, dx,
    dy, valid)`` are ``(k, n)`` too, so that per-line slices are contiguous.
    """
    k, n = neighbors_t.shape
    if time_horizon <= 0.0 or dt <= 0.0:
        raise ValueError("time_horizon and dt must be positive")
    if k == 0 or n == 0:
        z = np.zeros((k, n))
        return z, z.copy(), np.ones((k, n)), z.copy(), np.zeros((k, n), dtype=bool)
    if neighbors_t.max() >= n:
        raise ValueError("neighbour index out of range")

    self_idx = np.arange(n)
    valid = (neighbors_t >= 0) & (neighbors_t != self_idx)
    nb = np.where(neighbors_t >= 0, neighbors_t, 0)

    x, y = positions[:, 0], positions[:, 1]
    vx, vy = velocities[:, 0], velocities[:, 1]
    rpx = x[nb] - x
    rpy = y[nb] - y
    rvx = vx - vx[nb]
    rvy = vy - vy[nb]
    dist_sq = rpx * rpx + rpy * rpy

    coincident = dist_sq < _COINCIDENT_SQ
    if coincident.any():
        # Deterministic tie-break: the neighbour with the larger index is taken
        # to lie a hair towards +x, so robot i separates towards -x (and the
        # neighbour, whose own constraint sees the mirror image, towards +x).
        sep = np.where(nb > self_idx, _COINCIDENT_SEP, -_COINCIDENT_SEP)
        rpx = np.where(coincident, sep, rpx)
        rpy = np.where(coincident, 0.0, rpy)
        dist_sq = rpx * rpx + rpy * rpy

    comb: FloatArray | np.float64
    if np.ndim(radius) == 0:
        comb = np.float64(2.0 * float(radius))
    else:
        rad = np.asarray(radius, dtype=np.float64)
        comb = rad + rad[nb]
    comb_sq = comb * comb

    inv_tau = 1.0 / time_horizon
    overlap = dist_sq <= comb_sq
    # w = relVel - relPos / tau (relPos / dt when already overlapping).
    any_overlap = bool(overlap.any())
    inv = np.where(overlap, 1.0 / dt, inv_tau) if any_overlap else np.float64(inv_tau)
    wx = rvx - inv * rpx
    wy = rvy - inv * rpy
    w_sq = wx * wx + wy * wy
    dot1 = wx * rpx + wy * rpy
    # Projection on the cut-off circle (also used when overlapping).
    circle = (dot1 < 0.0) & (dot1 * dot1 > comb_sq * w_sq)
    circle |= overlap

    w_len = np.sqrt(w_sq)
    degenerate = circle & (w_len < _TINY)
    if degenerate.any():
        # w == 0 (only possible when overlapping): push straight apart.
        d_len = np.sqrt(dist_sq)
        wx = np.where(degenerate, -rpx / d_len * _TINY, wx)
        wy = np.where(degenerate, -rpy / d_len * _TINY, wy)
        w_len = np.where(degenerate, _TINY, w_len)
    inv_w = 1.0 / np.maximum(w_len, _TINY)
    ux_c = wx * inv_w  # unit w
    uy_c = wy * inv_w
    scale_c = comb * inv - w_len

    # Projection on the legs of the truncated cone.
    leg = np.sqrt(np.maximum(dist_sq - comb_sq, 0.0))
    signed_leg = np.where(rpx * wy - rpy * wx > 0.0, leg, -leg)  # left / right
    inv_d = 1.0 / dist_sq
    ldx = (rpx * signed_leg - rpy * comb) * inv_d
    ldy = (rpx * comb + rpy * signed_leg) * inv_d
    dot2 = rvx * ldx + rvy * ldy

    dx = np.where(circle, uy_c, ldx)
    dy = np.where(circle, -ux_c, ldy)
    ux = np.where(circle, scale_c * ux_c, dot2 * ldx - rvx)
    uy = np.where(circle, scale_c * uy_c, dot2 * ldy - rvy)

    px = vx + responsibility_t * ux
    py = vy + responsibility_t * uy
    return px, py, dx, dy, valid


def orca_half_planes(
    positions: np.ndarray,
    velocities: np.ndarray,
    neighbors: np.ndarray,
    radius: float | np.ndarray,
    time_horizon: float,
    dt: float,
    responsibility: np.ndarray | float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compute the ORCA half-planes of every robot against its neighbours.

    Args:
        positions: ``(n, 2)`` robot centres.
        velocities: ``(n, 2)`` current velocities.
        neighbors: ``(n, k)`` integer indices into ``positions``; ``-1`` is
            padding, and a robot listed as its own neighbour is ignored.
        radius: robot radius, scalar or ``(n,)``; the combined radius of a
            pair is ``radius[i] + radius[j]``.
        time_horizon: ``tau`` in seconds; velocities are collision-free for
            this long.
        dt: control period in seconds; overlapping robots get a constraint
            that separates them within one period.
        responsibility: scalar or ``(n, k)`` share of the avoidance robot
            ``i`` takes for each neighbour (0.5 reciprocal, 1.0 when the
            neighbour does not react).

    Returns:
        ``(point, direction, valid)`` of shapes ``(n, k, 2)``, ``(n, k, 2)``
        and ``(n, k)``.  ``direction`` is a unit vector; the permitted side of
        each line is its left, i.e. ``v`` is permitted iff
        ``det(direction, point - v) <= 0``.  Invalid (padding) entries have
        ``point = 0`` and ``direction = (1, 0)``.

    Raises:
        ValueError: on non-positive ``time_horizon``/``dt``, an out-of-range
            neighbour index or a mis-shaped ``radius``.
    """
    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    nbr = np.asarray(neighbors, dtype=np.int64)
    rad: float | FloatArray
    n = pos.shape[0]
    rad = float(radius) if np.ndim(radius) == 0 else _per_robot(radius, n, "radius")
    px, py, dx, dy, valid = _half_planes_xy(
        pos, vel, nbr.T, rad, time_horizon, dt, _responsibility_t(responsibility)
    )
    point = np.stack([np.where(valid, px, 0.0).T, np.where(valid, py, 0.0).T], axis=-1)
    direction = np.stack(
        [np.where(valid, dx, 1.0).T, np.where(valid, dy, 0.0).T], axis=-1
    )
    return point, direction, valid.T.copy()


def _responsibility_t(responsibility: np.ndarray | float) -> FloatArray | float:
    """Scalar responsibility as float, an ``(n, k)`` array as its ``(k, n)`` view."""
    if np.ndim(responsibility) == 0:
        return float(responsibility)
    return np.asarray(responsibility, dtype=np.float64).T


# --------------------------------------------------------------------------
# Linear programs
# --------------------------------------------------------------------------


def _lp2(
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
        parallel = np.abs(den) <= _PARALLEL_EPS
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
        shrink = np.where(norm_sq > r * r, r / np.sqrt(np.maximum(norm_sq, _TINY)), 1.0)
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


def _lp3(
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
    parallel = np.abs(den) <= _PARALLEL_EPS
    same_dir = (dx * dxj + dy * dyj) > 0.0
    keep = _strict_upper(m)[:, :, None] & valid[:, None, :] & ~(parallel & same_dir)
    num = dxj * (py - pyj) - dyj * (px - pxj)
    t = num / np.where(parallel, 1.0, den)
    qx = np.where(parallel, 0.5 * (px + pxj), px + t * dx)
    qy = np.where(parallel, 0.5 * (py + pyj), py + t * dy)
    ex = dxj - dx
    ey = dyj - dy
    e_len = np.sqrt(ex * ex + ey * ey)
    inv_e = 1.0 / np.where(e_len > _TINY, e_len, 1.0)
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
    gx, gy, g_fail = _lp2(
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


def _solve_lp_xy(
    px: FloatArray,
    py: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    valid: BoolArray,
    pref: FloatArray,
    r: FloatArray,
) -> FloatArray:
    """Line-major (``(m, n)`` components) :func:`solve_lp`; returns ``(n, 2)``."""
    rx, ry, fail_at = _lp2(px, py, dx, dy, valid, pref[:, 0], pref[:, 1], r, False)
    m = px.shape[0]
    failed = fail_at < m
    if failed.any():
        idx = np.flatnonzero(failed)
        fx, fy = _lp3(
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


def solve_lp(
    point: np.ndarray,
    direction: np.ndarray,
    valid: np.ndarray,
    pref_velocity: np.ndarray,
    max_speed: float | np.ndarray,
) -> np.ndarray:
    """Solve every robot's ORCA linear program.

    For each robot, returns the velocity closest to ``pref_velocity`` inside
    the disc ``|v| <= max_speed`` that satisfies all valid half-planes
    (``det(direction, point - v) <= 0``).  The half-planes are processed in
    order by the exact incremental algorithm of the paper.  When they are
    infeasible together with the disc, returns the velocity within the disc
    that minimises the maximum violation ``max_l det(direction_l, point_l -
    v)`` (the paper's 3-D LP fallback); only robots whose LP failed pay for
    it.

    Args:
        point: ``(n, m, 2)`` a point on each line.
        direction: ``(n, m, 2)`` unit direction of each line.
        valid: ``(n, m)`` bool; invalid lines are ignored.
        pref_velocity: ``(n, 2)`` preferred velocities.
        max_speed: scalar or ``(n,)`` positive speed limits.

    Returns:
        ``(n, 2)`` velocities, each of norm at most ``max_speed`` (up to
        rounding).
    """
    pt = np.asarray(point, dtype=np.float64)
    di = np.asarray(direction, dtype=np.float64)
    ok = np.asarray(valid, dtype=bool)
    pref = np.asarray(pref_velocity, dtype=np.float64)
    r = _per_robot(max_speed, pref.shape[0], "max_speed")
    px = np.ascontiguousarray(pt[..., 0].T)
    py = np.ascontiguousarray(pt[..., 1].T)
    dx = np.ascontiguousarray(di[..., 0].T)
    dy = np.ascontiguousarray(di[..., 1].T)
    return _solve_lp_xy(px, py, dx, dy, np.ascontiguousarray(ok.T), pref, r)


def orca_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    pref_velocities: np.ndarray,
    neighbors: np.ndarray,
    radius: float | np.ndarray,
    max_speed: float | np.ndarray,
    time_horizon: float,
    dt: float,
    responsibility: np.ndarray | float = 0.5,
    backend: str = "numba",
) -> np.ndarray:
    """Compute collision-free velocities: :func:`orca_half_planes` + :func:`solve_lp`.

    Args:
        positions: ``(n, 2)`` robot centres.
        velocities: ``(n, 2)`` current velocities.
        pref_velocities: ``(n, 2)`` preferred velocities.
        neighbors: ``(n, k)`` neighbour indices, ``-1`` padding.
        radius: robot radius, scalar or ``(n,)``.
        max_speed: speed limit, scalar or ``(n,)``.
        time_horizon: ``tau`` in seconds.
        dt: control period in seconds.
        responsibility: scalar or ``(n, k)`` share of avoidance (0.5
            reciprocal, 1.0 against non-reacting neighbours).
        backend: ``"numba"`` (compiled, one robot at a time; the default) or
            ``"numpy"`` (this module's vectorised arrays). Same algorithm and
            conventions; tested to agree.

    Returns:
        ``(n, 2)`` new velocities.
    """
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be 'numba' or 'numpy': got {backend!r}")
    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    nbr = np.asarray(neighbors, dtype=np.int64)
    pref = np.asarray(pref_velocities, dtype=np.float64)
    n = pos.shape[0]
    rad: float | FloatArray
    rad = float(radius) if np.ndim(radius) == 0 else _per_robot(radius, n, "radius")
    r = _per_robot(max_speed, n, "max_speed")
    if backend == "numba":
        return _numba_velocities(
            pos, vel, pref, nbr, radius, r, time_horizon, dt, responsibility
        )
    px, py, dx, dy, valid = _half_planes_xy(
        pos, vel, nbr.T, rad, time_horizon, dt, _responsibility_t(responsibility)
    )
    return _solve_lp_xy(px, py, dx, dy, valid, pref, r)


def _numba_velocities(
    pos: FloatArray,
    vel: FloatArray,
    pref: FloatArray,
    nbr: IntArray,
    radius: float | np.ndarray,
    max_speed: FloatArray,
    time_horizon: float,
    dt: float,
    responsibility: np.ndarray | float,
) -> FloatArray:
    from segswarm.policies.orca_kernel import orca_kernel

    n, k = nbr.shape if nbr.ndim == 2 else (pos.shape[0], 0)
    if time_horizon <= 0.0 or dt <= 0.0:
        raise ValueError("time_horizon and dt must be positive")
    if k and nbr.max() >= n:
        raise ValueError("neighbour index out of range")
    rad = _per_robot(radius, n, "radius")
    resp = np.broadcast_to(np.asarray(responsibility, dtype=np.float64), (n, k))
    out = np.empty((n, 2))
    orca_kernel(
        np.ascontiguousarray(pos),
        np.ascontiguousarray(vel),
        np.ascontiguousarray(pref),
        np.ascontiguousarray(nbr.reshape(n, k)),
        rad,
        np.ascontiguousarray(max_speed),
        float(time_horizon),
        float(dt),
        np.ascontiguousarray(resp),
        out,
    )
    return out
