"""The compiled kernels of a control step's contact handling.

:func:`speculate` is the speculative contact pass that :class:`segswarm.sim.world.World`
runs before every pymunk substep (the world module's docstring says why):
from every candidate pair of robots, and from every robot near an obstacle, it
takes the closing speed that would make them overlap by more than the allowed
amount at the end of the substep. :func:`near_pairs` finds the candidate pairs,
the robots close enough to touch within the control step, from a cell list;
:func:`robot_contacts` reads the robot pairs in contact from pymunk's arbiters
after a substep.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def speculate(
    pos: np.ndarray,
    vel: np.ndarray,
    pi: np.ndarray,
    pj: np.ndarray,
    radii: np.ndarray,
    overlap: float,
    h: float,
    tol: float,
    max_sweeps: int,
    hit: np.ndarray,
    oi: np.ndarray,
    onx: np.ndarray,
    ony: np.ndarray,
    ogap: np.ndarray,
    ohit: np.ndarray,
) -> int:
    """Limit closing speeds so that no pair overlaps by more than ``overlap``.

    Projected Gauss-Seidel on unit masses over the candidate pairs (pi, pj):
    pair k may close at most at ``(gap_k + overlap) / h`` over the coming
    substep h (not at all once it overlaps that much: pulling apart is left to
    pymunk's positional correction), and its accumulated impulse stays >= 0
    (contacts push, never pull). ``vel`` is changed in place.

    ``hit[k]`` is set where pair k exchanged an impulse and, moving straight on
    at the velocities it came in with, would have touched within h: it collided,
    even where the impulse leaves the two a hair apart (motion across the line
    of centres widens the gap the pass allowed for). An impulse to a pair that
    would have just missed (the pass looks along the line of centres only) is
    not a contact.

    Robot-obstacle constraints (robot ``oi[c]``, unit normal ``(onx, ony)[c]``
    pointing away from the obstacle, gap ``ogap[c]`` between the robot's disc
    and the obstacle) join the same sweeps, after the pairs: the obstacle is
    static (infinite mass), so the robot takes the whole impulse and may close
    at most at ``(gap + overlap) / h``. ``ohit[c]`` flags the ones that
    collided. Without obstacle constraints the pairs are solved exactly as
    before they existed.

    Returns:
        The number of sweeps that changed a velocity (0: nothing to do).
    """
    vmax = 0.0
    for i in range(vel.shape[0]):
        vmax = max(vmax, math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2))
    # Only pairs allowed to close slower than two robots can: a compact list.
    m = pi.shape[0]
    act = np.empty(m, dtype=np.int64)
    nx = np.empty(m)
    ny = np.empty(m)
    allow = np.empty(m)
    na = 0
    for k in range(m):
        i, j = pi[k], pj[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        a = max(0.0, (d - (radii[i] + radii[j]) + overlap) / h)
        if a >= 2.0 * vmax:
            continue
        act[na] = k
        if d > 0.0:
            nx[na] = dx / d
            ny[na] = dy / d
        else:  # coincident centres: any direction separates them
            nx[na] = 1.0
            ny[na] = 0.0
        allow[na] = a
        na += 1
    # Relative velocities the pairs came in with, for the contact test.
    rvx = np.empty(na)
    rvy = np.empty(na)
    for q in range(na):
        i, j = pi[act[q]], pj[act[q]]
        rvx[q] = vel[j, 0] - vel[i, 0]
        rvy[q] = vel[j, 1] - vel[i, 1]
    lam = np.zeros(na)
    # Obstacle constraints that the robot could reach within h.
    mo = oi.shape[0]
    oact = np.empty(mo, dtype=np.int64)
    oallow = np.empty(mo)
    oclose = np.empty(mo)
    no = 0
    for c in range(mo):
        a = max(0.0, (ogap[c] + overlap) / h)
        if a >= vmax:
            continue
        oact[no] = c
        oallow[no] = a
        i = oi[c]
        oclose[no] = -(vel[i, 0] * onx[c] + vel[i, 1] * ony[c])
        no += 1
    olam = np.zeros(no)
    sweeps = 0
    for _ in range(max_sweeps):
        worst = 0.0
        for q in range(na):
            i, j = pi[act[q]], pj[act[q]]
            close = (vel[i, 0] - vel[j, 0]) * nx[q] + (vel[i, 1] - vel[j, 1]) * ny[q]
            excess = close - allow[q]
            new = max(lam[q] + 0.5 * excess, 0.0)
            dl = new - lam[q]
            if dl == 0.0:
                continue
            worst = max(worst, abs(excess))
            lam[q] = new
            vel[i, 0] -= dl * nx[q]
            vel[i, 1] -= dl * ny[q]
            vel[j, 0] += dl * nx[q]
            vel[j, 1] += dl * ny[q]
        for q in range(no):
            c = oact[q]
            i = oi[c]
            close = -(vel[i, 0] * onx[c] + vel[i, 1] * ony[c])
            excess = close - oallow[q]
            new = max(olam[q] + excess, 0.0)
            dl = new - olam[q]
            if dl == 0.0:
                continue
            worst = max(worst, abs(excess))
            olam[q] = new
            vel[i, 0] += dl * onx[c]
            vel[i, 1] += dl * ony[c]
        if worst == 0.0:
            break
        sweeps += 1
        if worst <= tol:
            break
    for q in range(na):
        if lam[q] > 0.0:
            i, j = pi[act[q]], pj[act[q]]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            # Smallest distance of d + rv t over t in [0, h], against the
            # pair's combined radius.
            rr = rvx[q] * rvx[q] + rvy[q] * rvy[q]
            t = 0.0 if rr == 0.0 else -(dx * rvx[q] + dy * rvy[q]) / rr
            t = min(max(t, 0.0), h)
            ex, ey = dx + rvx[q] * t, dy + rvy[q] * t
            diameter = radii[i] + radii[j]
            if ex * ex + ey * ey < diameter * diameter:
                hit[act[q]] = True
    for q in range(no):
        # Moving straight on, the robot would have reached the obstacle.
        if olam[q] > 0.0 and oclose[q] * h > ogap[oact[q]]:
            ohit[oact[q]] = True
    return sweeps


@njit(cache=True, inline="always")
def _cells(
    skey: np.ndarray, starts: np.ndarray, dense: bool, first: int, stop: int
) -> tuple[int, int]:
    """Slice of the cell-sorted robots whose cell keys are in [first, stop)."""
    if dense:
        return starts[first], starts[stop]
    return int(np.searchsorted(skey, first)), int(np.searchsorted(skey, stop))


@njit(cache=True)
def near_pairs(pos: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of robots closer than ``reach``, from a cell list.

    Cells of side ``reach``, so a robot's partners lie in the 3 x 3 cells around
    it. Robots are counting-sorted into a dense table of cells when their
    bounding box holds few enough cells (the usual case: O(n), no searching);
    robots spread far apart fall back to binary search in the sorted keys.
    """
    n = pos.shape[0]
    if n < 2:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty
    inv = 1.0 / reach
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx[i] = math.floor(pos[i, 0] * inv)
        cy[i] = math.floor(pos[i, 1] * inv)
    x0 = cx.min() - 1
    y0 = cy.min() - 1
    height = cy.max() - y0 + 2
    width = cx.max() - x0 + 2
    key = (cx - x0) * height + (cy - y0)
    dense = width * height <= 4 * n + 4096
    if dense:
        starts = np.zeros(width * height + 1, dtype=np.int64)
        for i in range(n):
            starts[key[i] + 1] += 1
        for c in range(width * height):
            starts[c + 1] += starts[c]
        fill = starts[:-1].copy()
        order = np.empty(n, dtype=np.int64)
        for i in range(n):
            order[fill[key[i]]] = i
            fill[key[i]] += 1
    else:
        starts = np.empty(0, dtype=np.int64)
        order = np.argsort(key, kind="mergesort")
    skey = key[order]
    xs = pos[order, 0].copy()
    ys = pos[order, 1].copy()
    r2 = reach * reach
    out_i = np.empty(8 * n, dtype=np.int64)
    out_j = np.empty(8 * n, dtype=np.int64)
    w = 0
    # Robots in cell order; each pair is met once: the later robots of the same
    # cell, then the cells (x, y + 1) and (x + 1, y - 1 .. y + 1).
    for t in range(n):
        k = skey[t]
        xi, yi, i = xs[t], ys[t], order[t]
        for part in range(3):
            if part == 0:
                lo, hi = _cells(skey, starts, dense, k, k + 1)
                lo = t + 1
            elif part == 1:
                lo, hi = _cells(skey, starts, dense, k + 1, k + 2)
            else:
                lo, hi = _cells(skey, starts, dense, k + height - 1, k + height + 2)
            if w + hi - lo > out_i.shape[0]:
                grow = max(out_i.shape[0], hi - lo)
                out_i = np.concatenate((out_i, np.empty(grow, dtype=np.int64)))
                out_j = np.concatenate((out_j, np.empty(grow, dtype=np.int64)))
            for u in range(lo, hi):
                dx = xs[u] - xi
                dy = ys[u] - yi
                out_i[w] = i
                out_j[w] = order[u]
                w += dx * dx + dy * dy < r2  # no branch: most candidates fail
    a, b = out_i[:w], out_j[:w]
    return np.minimum(a, b), np.maximum(a, b)


@njit(cache=True)
def robot_contacts(
    arbiters: np.ndarray, sorted_ids: np.ndarray, robot_of_sorted: np.ndarray
) -> np.ndarray:
    """(c, 2) robot pairs (i < j) of pymunk's arbiters that have contact points.

    ``arbiters`` holds (body a id, body b id, contact count) rows; a robot's
    row in ``sorted_ids`` (its body ids sorted) maps back to the robot through
    ``robot_of_sorted``. Arbiters with a body that is not a robot (an
    obstacle), and cached ones with no contact point, are left out; the rest
    keep pymunk's order.
    """
    n = sorted_ids.shape[0]
    out = np.empty((arbiters.shape[0], 2), dtype=np.intp)
    if n == 0:
        return out[:0]
    w = 0
    for t in range(arbiters.shape[0]):
        if arbiters[t, 2] == 0:
            continue
        ia = min(np.searchsorted(sorted_ids, arbiters[t, 0]), n - 1)
        ib = min(np.searchsorted(sorted_ids, arbiters[t, 1]), n - 1)
        if sorted_ids[ia] == arbiters[t, 0] and sorted_ids[ib] == arbiters[t, 1]:
            a, b = robot_of_sorted[ia], robot_of_sorted[ib]
            out[w, 0] = min(a, b)
            out[w, 1] = max(a, b)
            w += 1
    return out[:w].copy()


__all__ = ["near_pairs", "robot_contacts", "speculate"]
