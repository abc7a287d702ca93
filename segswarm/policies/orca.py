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
    * The tolerances (parallel lines, coincident robots) and the input checks
      are shared with the compiled kernel: :mod:`segswarm.policies.orca_common`.
      The linear programs themselves are in :mod:`segswarm.policies.orca_lp`.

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

from segswarm.policies.orca_common import (
    COINCIDENT_SEP,
    COINCIDENT_SQ,
    PARALLEL_EPS,
    TINY,
    OrcaInputs,
    check_orca_inputs,
    per_robot,
)
from segswarm.policies.orca_kernel import orca_kernel
from segswarm.policies.orca_lp import solve_lp_xy

__all__ = [
    "obstacle_half_planes",
    "orca_half_planes",
    "orca_velocities",
    "solve_lp",
    "swarm_velocities",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


def _half_planes_xy(
    inputs: OrcaInputs,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """Component-wise ORCA half-planes in line-major layout.

    The returned ``(px, py, dx, dy, valid)`` are ``(k, n)``, the transposes of
    the public ``(n, k)`` arrays, so that per-line slices are contiguous.
    """
    positions, velocities = inputs.positions, inputs.velocities
    neighbors_t = inputs.neighbors.T
    responsibility_t = inputs.responsibility.T
    time_horizon, dt = inputs.time_horizon, inputs.dt
    k, n = neighbors_t.shape
    if k == 0 or n == 0:
        z = np.zeros((k, n))
        return z, z.copy(), np.ones((k, n)), z.copy(), np.zeros((k, n), dtype=bool)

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

    coincident = dist_sq < COINCIDENT_SQ
    if coincident.any():
        # Deterministic tie-break: the neighbour with the larger index is taken
        # to lie a hair towards +x, so robot i separates towards -x (and the
        # neighbour, whose own constraint sees the mirror image, towards +x).
        sep = np.where(nb > self_idx, COINCIDENT_SEP, -COINCIDENT_SEP)
        rpx = np.where(coincident, sep, rpx)
        rpy = np.where(coincident, 0.0, rpy)
        dist_sq = rpx * rpx + rpy * rpy

    rad = inputs.radius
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
    degenerate = circle & (w_len < TINY)
    if degenerate.any():
        # w == 0 (only possible when overlapping): push straight apart.
        d_len = np.sqrt(dist_sq)
        wx = np.where(degenerate, -rpx / d_len * TINY, wx)
        wy = np.where(degenerate, -rpy / d_len * TINY, wy)
        w_len = np.where(degenerate, TINY, w_len)
    inv_w = 1.0 / np.maximum(w_len, TINY)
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
            neighbour index or a mis-shaped array (see
            :func:`segswarm.policies.orca_common.check_orca_inputs`).
    """
    inputs = check_orca_inputs(
        positions, velocities, neighbors, radius, time_horizon, dt, responsibility
    )
    px, py, dx, dy, valid = _half_planes_xy(inputs)
    point = np.stack([np.where(valid, px, 0.0).T, np.where(valid, py, 0.0).T], axis=-1)
    direction = np.stack(
        [np.where(valid, dx, 1.0).T, np.where(valid, dy, 0.0).T], axis=-1
    )
    return point, direction, valid.T.copy()


def _obstacle_xy(
    normals: np.ndarray,
    gaps: np.ndarray,
    valid: np.ndarray,
    time_horizon: float,
    dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """Obstacle half-planes, line-major ``(K, n)`` (:func:`obstacle_half_planes`)."""
    nx = np.asarray(normals[..., 0], dtype=np.float64).T
    ny = np.asarray(normals[..., 1], dtype=np.float64).T
    g = np.asarray(gaps, dtype=np.float64).T
    lim = -g / np.where(g >= 0.0, time_horizon, dt)
    return lim * nx, lim * ny, ny.copy(), -nx, np.asarray(valid, dtype=bool).T


def obstacle_half_planes(
    normals: np.ndarray,
    gaps: np.ndarray,
    valid: np.ndarray,
    time_horizon: float,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ORCA half-planes of static obstacles (full responsibility).

    A convex obstacle lies entirely behind the line tangent to it at the point
    nearest the robot, so a robot whose velocity ``v`` keeps
    ``v . n >= -gap / time_horizon`` (n: the unit normal from that point to the
    robot, gap: the free distance between the robot's disc and the obstacle)
    cannot touch it within ``time_horizon``: the velocity obstacle of that
    half-space, which contains the obstacle's. The obstacle does not react, so
    the robot takes the whole manoeuvre. A robot already overlapping one
    (gap < 0) must leave it within one control period: ``v . n >= -gap / dt``.

    Args:
        normals: ``(n, K, 2)`` unit normals, pointing away from each obstacle.
        gaps: ``(n, K)`` gaps, m (negative: overlapping).
        valid: ``(n, K)`` bool; invalid entries are ignored.
        time_horizon: obstacles' time horizon, s.
        dt: control period, s.

    Returns:
        ``(point, direction, valid)`` as :func:`orca_half_planes` returns them.
    """
    px, py, dx, dy, ok = _obstacle_xy(normals, gaps, valid, time_horizon, dt)
    point = np.stack([np.where(ok, px, 0.0).T, np.where(ok, py, 0.0).T], axis=-1)
    direction = np.stack([np.where(ok, dx, 1.0).T, np.where(ok, dy, 0.0).T], axis=-1)
    return point, direction, ok.T.copy()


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
    r = per_robot(max_speed, pref.shape[0], "max_speed")
    px = np.ascontiguousarray(pt[..., 0].T)
    py = np.ascontiguousarray(pt[..., 1].T)
    dx = np.ascontiguousarray(di[..., 0].T)
    dy = np.ascontiguousarray(di[..., 1].T)
    return solve_lp_xy(px, py, dx, dy, np.ascontiguousarray(ok.T), pref, r)


def _kernel_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    pref: np.ndarray,
    neighbors: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    time_horizon: float,
    dt: float,
    responsibility: np.ndarray,
    obstacles: tuple[np.ndarray, np.ndarray, np.ndarray],
    obstacle_horizon: float,
) -> np.ndarray:
    """The compiled backend on inputs already checked: (n,) radii and speeds."""
    o_n, o_g, o_v = obstacles
    out = np.empty((positions.shape[0], 2))
    orca_kernel(
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(velocities, dtype=np.float64),
        np.ascontiguousarray(pref, dtype=np.float64),
        np.ascontiguousarray(neighbors, dtype=np.int64),
        radius,
        max_speed,
        time_horizon,
        dt,
        responsibility,
        PARALLEL_EPS,
        COINCIDENT_SQ,
        COINCIDENT_SEP,
        TINY,
        out,
        np.ascontiguousarray(o_n[..., 0]),
        np.ascontiguousarray(o_n[..., 1]),
        np.ascontiguousarray(o_g),
        np.ascontiguousarray(o_v),
        obstacle_horizon,
    )
    return out


def swarm_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    pref_velocities: np.ndarray,
    neighbors: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    time_horizon: float,
    dt: float,
    responsibility: np.ndarray,
) -> np.ndarray:
    """:func:`orca_velocities` (compiled backend, no obstacles) for the env's own step.

    The env's arrays are the right shapes by construction (float64 (n, 2)
    positions, velocities and preferences, int64 (n, k) neighbours, float64
    (n,) radii and speeds and (n, k) responsibilities), so the per-call
    checks and conversions of :func:`orca_velocities` are skipped; the result
    is the same (tested).
    """
    return _kernel_velocities(
        positions,
        velocities,
        pref_velocities,
        neighbors,
        radius,
        max_speed,
        time_horizon,
        dt,
        np.ascontiguousarray(responsibility, dtype=np.float64),
        _no_obstacles(positions.shape[0]),
        1.0,
    )


def _no_obstacles(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Empty (normals, gaps, valid) obstacle arrays for n robots."""
    return np.zeros((n, 0, 2)), np.zeros((n, 0)), np.zeros((n, 0), bool)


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
    obstacles: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    obstacle_horizon: float = 1.0,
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
        obstacles: Static obstacles near each robot, ``(normals, gaps,
            valid)`` of shapes ``(n, K, 2)``, ``(n, K)``, ``(n, K)``
            (:func:`obstacle_half_planes`); their lines follow the
            neighbours' in every robot's linear program. None: no obstacles.
        obstacle_horizon: the obstacles' time horizon, s.

    Returns:
        ``(n, 2)`` new velocities.
    """
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be 'numba' or 'numpy': got {backend!r}")
    inputs = check_orca_inputs(
        positions, velocities, neighbors, radius, time_horizon, dt, responsibility
    )
    n = inputs.positions.shape[0]
    pref = np.asarray(pref_velocities, dtype=np.float64)
    r = per_robot(max_speed, n, "max_speed")
    if obstacles is None:
        o_n, o_g, o_v = _no_obstacles(n)
    else:
        o_n = np.asarray(obstacles[0], dtype=np.float64).reshape(n, -1, 2)
        o_g = np.asarray(obstacles[1], dtype=np.float64).reshape(n, -1)
        o_v = np.asarray(obstacles[2], dtype=bool).reshape(n, -1)
        if not obstacle_horizon > 0.0:
            raise ValueError(f"obstacle_horizon must be > 0: got {obstacle_horizon}")
    if backend == "numba":
        return _kernel_velocities(
            inputs.positions,
            inputs.velocities,
            pref,
            inputs.neighbors,
            inputs.radius,
            r,
            inputs.time_horizon,
            inputs.dt,
            np.ascontiguousarray(inputs.responsibility),
            (o_n, o_g, o_v),
            float(obstacle_horizon),
        )
    px, py, dx, dy, valid = _half_planes_xy(inputs)
    if o_g.shape[1]:
        ox, oy, odx, ody, ov = _obstacle_xy(o_n, o_g, o_v, obstacle_horizon, inputs.dt)
        px, py = np.concatenate([px, ox]), np.concatenate([py, oy])
        dx, dy = np.concatenate([dx, odx]), np.concatenate([dy, ody])
        valid = np.concatenate([valid, ov])
    return solve_lp_xy(
        np.ascontiguousarray(px),
        np.ascontiguousarray(py),
        np.ascontiguousarray(dx),
        np.ascontiguousarray(dy),
        np.ascontiguousarray(valid),
        pref,
        r,
    )
