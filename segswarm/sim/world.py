"""The pymunk world: robot bodies, commanded velocities, substeps, contacts.

This is the only module of segswarm that calls pymunk. Robots are dynamic circle
bodies of unit mass with infinite moment, no gravity, friction or elasticity.

One control step of period dt, in ``substeps`` pymunk steps of h = dt/substeps:

1. Every robot's velocity is set to its command, once per control step. A robot
   that touches nothing keeps it: it moves exactly ``v * dt`` (q' = u).
2. Before each substep, a *speculative contact* pass (compiled, below) takes
   from every pair of robots the closing speed that would make them overlap by
   more than half the collision slop at the end of the substep, with equal and
   opposite impulses along the line of centres (a perfectly inelastic,
   frictionless contact), solved for all pairs at once. Robots that already
   touch may not close at all, so a command never pushes them into each other.
3. pymunk steps: it moves the bodies, finds the contacts, stops any closing
   speed still left between touching robots, pushes overlaps beyond the slop
   apart and reports which robots touch.

A velocity keeps what contacts left of it until the next command.

Why the speculative pass: pymunk (Chipmunk2D) finds a contact only once two
circles overlap, after it has moved them, so robots meeting at closing speed u
sink up to ``u * h`` into each other before its solver can act (a whole radius at
the fastest speed the config accepts); and a command written into robots that
already touch drives them into each other again at every control step. Driving
the bodies through pivot joints of bounded force (pymunk's top-down examples)
lets the solver win against the drive, but not against that first-contact
overlap; measured, both leave overlaps of 40-100 % of a radius in crowds, while
with this pass they stay within about 2 %.

Bulk reads and writes go through :mod:`pymunk.batch`, with buffers reused per
thread because a ``pymunk.batch.Buffer`` never frees its native arrays.

The space is built fresh by every :class:`World` (one per episode), because pymunk
caches contact state between steps. Static obstacles (segments, polygons) can be
added to the same space later: pymunk collides robots with them and
:meth:`World.step` ignores contacts with bodies that are not robots. The
speculative pass covers robot pairs only, so a robot meeting an obstacle would
sink in by up to one substep of motion before pymunk pushes it out, unless the
pass learns about obstacles too.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pymunk
import pymunk.batch as pb
from numba import njit

from segswarm.sim.obstacles import Map, Obstacle, Polygon, Segment, obstacle_gaps

MAX_COORDINATE = 1e6
"""Largest |x| or |y| of a robot, m, that the world is made for.

Far beyond it, float64 positions lose the resolution the slop needs (1e-7 m at
1e9 m) and the integer cell keys of the pair search overflow.
"""

# Positional correction: pymunk leaves this fraction of an overlap after one
# second (60 % is removed in a substep of 0.05 s). The speculative pass keeps
# overlaps within the slop, so it rarely acts; pymunk advises against 0.
_COLLISION_BIAS = 1e-8
# The speculative pass stops once no pair closes faster than allowed by more
# than a fifth of its allowed overlap per substep. Free space needs no sweep,
# a crowd squeezed from all sides tens; the cap bounds a pathological step
# (what is left over, pymunk's own solver and correction handle).
_MAX_SWEEPS = 200

_POS_VEL = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_VEL = pb.BodyFields.VELOCITY
_ID_VEL = pb.BodyFields.BODY_ID | pb.BodyFields.VELOCITY
_ARB = (
    pb.ArbiterFields.BODY_A_ID
    | pb.ArbiterFields.BODY_B_ID
    | pb.ArbiterFields.CONTACT_COUNT
)


class _Buffers(threading.local):
    """pymunk batch buffers, one reusable pair per thread.

    ``pymunk.batch.Buffer`` allocates native arrays that it never frees (pymunk
    7.4), so a Buffer per World leaked with every episode. Reused, they stay the
    size of the largest world seen. One pair per thread, because pymunk's native
    calls may release the GIL while they fill a buffer.
    """

    def __init__(self) -> None:
        self.read = pb.Buffer()
        self.write = pb.Buffer()


_BUFFERS = _Buffers()


@njit(cache=True)
def _speculate(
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
def _near_pairs(pos: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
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


def _static_shapes(body: pymunk.Body, ob: Obstacle) -> list[pymunk.Shape]:
    """The pymunk shapes of one obstacle on its static ``body``."""
    shape: pymunk.Shape
    if isinstance(ob, Polygon):
        shape = pymunk.Poly(body, list(ob.vertices), radius=0.0)
    elif isinstance(ob, Segment):
        shape = pymunk.Segment(body, ob.a, ob.b, ob.radius)
    else:
        shape = pymunk.Circle(body, ob.radius, ob.center)
    shape.friction = 0.0
    shape.elasticity = 0.0
    return [shape]


class World:
    """A pymunk space of n disc robots whose velocities are commanded.

    Args:
        positions: (n, 2) initial positions, m.
        radius: Robot disc radius, m.
        collision_slop: pymunk's allowed overlap, m.
        obstacles: Static obstacles (a :class:`~segswarm.sim.obstacles.Map`),
            each a static pymunk body and shape; None: none.

    Attributes:
        positions: (n, 2) positions after the last step, m.
        velocities: (n, 2) velocities after the last step (the commands, less
            what contacts took), m/s.
        sweeps: Sweeps of the speculative pass in the last step (solver effort).
        obstacle_contacts: (c, 2) sorted unique (robot, obstacle index) pairs in
            contact in any substep of the last step: touching in pymunk, or
            stopped from overlapping by the speculative pass.
    """

    def __init__(
        self,
        positions: np.ndarray,
        radius: float | np.ndarray,
        collision_slop: float,
        obstacles: Map | None = None,
    ) -> None:
        self.n = int(positions.shape[0])
        # Every robot's disc radius; ``radius`` is the largest (the reach of
        # candidate pairs), ``min_radius`` the smallest.
        self.radii = np.ascontiguousarray(
            np.broadcast_to(np.asarray(radius, dtype=np.float64), (self.n,))
        )
        if self.n and not (np.all(np.isfinite(self.radii)) and self.radii.min() > 0):
            raise ValueError(f"radius must be > 0 and finite: got {radius!r}")
        self.radius = float(self.radii.max(initial=0.0))
        self.min_radius = float(self.radii.min()) if self.n else 0.0
        self.space = pymunk.Space()
        self.space.collision_slop = float(collision_slop)
        self.space.collision_bias = _COLLISION_BIAS
        self.space.gravity = (0.0, 0.0)
        # Created now (pymunk makes it on first use), so that the space's bodies
        # are always the listed ones plus this one.
        _ = self.space.static_body
        self._bodies: list[pymunk.Body] = []
        for (x, y), r in zip(positions, self.radii.tolist(), strict=True):
            body = pymunk.Body(1.0, float("inf"))
            body.position = (float(x), float(y))
            shape = pymunk.Circle(body, r)
            shape.friction = 0.0
            shape.elasticity = 0.0
            self.space.add(body, shape)
            self._bodies.append(body)
        self.map = obstacles if obstacles is not None and not obstacles.empty else None
        self._obstacle_bodies: list[pymunk.Body] = []
        if self.map is not None:
            for ob in self.map.obstacles:
                # One static body per obstacle: contacts name the obstacle.
                body = pymunk.Body(body_type=pymunk.Body.STATIC)
                self.space.add(body, *_static_shapes(body, ob))
                self._obstacle_bodies.append(body)
        self._index_bodies()
        self.obstacle_contacts = np.zeros((0, 2), dtype=np.intp)
        self.positions = np.array(positions, dtype=np.float64)
        self.velocities = np.zeros((self.n, 2), dtype=np.float64)
        self.sweeps = 0

    def _index_bodies(self) -> None:
        # pymunk.batch walks every body of the space (the static body and any
        # obstacle too) in its native order; map robots to their records there.
        buf = _BUFFERS.read
        buf.clear()
        pb.get_space_bodies(self.space, _ID_VEL, buf)
        native_ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        robot_of_id = {b.id: i for i, b in enumerate(self._bodies)}
        self._records = int(native_ids.shape[0])
        self._rows = np.empty(self.n, dtype=np.intp)
        for row, body_id in enumerate(native_ids.tolist()):
            if body_id in robot_of_id:
                self._rows[robot_of_id[body_id]] = row
        # Robots are added first, in order, and never removed: their records
        # come first, in robot order (checked, not assumed), so reads slice.
        self._in_order = bool(np.array_equal(self._rows, np.arange(self.n)))
        # What a velocity write gives the bodies that are not robots: their own.
        vel = np.frombuffer(buf.float_buf(), dtype=np.float64)
        self._native_vel = vel.reshape(self._records, 2).copy()
        ids = np.array([b.id for b in self._bodies], dtype=np.uintp)
        self._robot_of_sorted = np.argsort(ids).astype(np.intp)
        self._sorted_ids = ids[self._robot_of_sorted]
        obs = np.array([b.id for b in self._obstacle_bodies], dtype=np.uintp)
        self._obstacle_of_sorted = np.argsort(obs).astype(np.intp)
        self._sorted_obstacle_ids = obs[self._obstacle_of_sorted]

    def __getstate__(self) -> dict[str, object]:
        # Index maps hold body ids, which change on load: rebuilt there.
        keep = (
            "n",
            "radius",
            "radii",
            "min_radius",
            "space",
            "_bodies",
            "map",
            "_obstacle_bodies",
            "obstacle_contacts",
            "positions",
            "velocities",
            "sweeps",
        )
        return {k: self.__dict__[k] for k in keep}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        _ = self.space.static_body
        self._index_bodies()

    def _check_index(self) -> None:
        # Bodies added since the last step (obstacles): index them anew. The
        # static body is created in __init__, so it is always one record.
        if len(self.space.bodies) + 1 != self._records:
            self._index_bodies()

    def _read(self) -> None:
        buf = _BUFFERS.read
        buf.clear()
        pb.get_space_bodies(self.space, _POS_VEL, buf)
        data = np.frombuffer(buf.float_buf(), dtype=np.float64)
        data = data.reshape(self._records, 4)
        robots = data[: self.n] if self._in_order else data[self._rows]
        self.positions = np.ascontiguousarray(robots[:, 0:2])
        self.velocities = np.ascontiguousarray(robots[:, 2:4])

    def _write_velocities(self, vel: np.ndarray) -> None:
        if self._in_order:
            self._native_vel[: self.n] = vel
        else:
            self._native_vel[self._rows] = vel
        buf = _BUFFERS.write
        buf.set_float_buf(self._native_vel)
        pb.set_space_bodies(self.space, _VEL, buf)

    def _contacts(self) -> np.ndarray:
        buf = _BUFFERS.read
        buf.clear()
        pb.get_space_arbiters(self.space, _ARB, buf)
        ints = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, 3)
        # pymunk keeps recently separated pairs cached with no contact points.
        ints = ints[ints[:, 2] > 0]
        if ints.shape[0] == 0:
            return np.zeros((0, 2), dtype=np.intp)
        if self.map is not None:
            self._found_obstacles.append(self._obstacle_pairs(ints))
        a = np.minimum(np.searchsorted(self._sorted_ids, ints[:, 0]), self.n - 1)
        b = np.minimum(np.searchsorted(self._sorted_ids, ints[:, 1]), self.n - 1)
        # Contacts with bodies that are not robots (obstacles) are not reported.
        robots = (self._sorted_ids[a] == ints[:, 0]) & (
            self._sorted_ids[b] == ints[:, 1]
        )
        a = self._robot_of_sorted[a[robots]]
        b = self._robot_of_sorted[b[robots]]
        return np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)

    def _obstacle_pairs(self, ints: np.ndarray) -> np.ndarray:
        """(robot, obstacle) rows of the arbiters ``ints`` (body ids, either order)."""
        out = []
        for ra, ob in ((0, 1), (1, 0)):
            r = np.minimum(np.searchsorted(self._sorted_ids, ints[:, ra]), self.n - 1)
            o = np.minimum(
                np.searchsorted(self._sorted_obstacle_ids, ints[:, ob]),
                len(self._obstacle_bodies) - 1,
            )
            hit = (self._sorted_ids[r] == ints[:, ra]) & (
                self._sorted_obstacle_ids[o] == ints[:, ob]
            )
            out.append(
                np.stack(
                    [self._robot_of_sorted[r[hit]], self._obstacle_of_sorted[o[hit]]],
                    axis=1,
                )
            )
        return np.concatenate(out).astype(np.intp)

    def _candidates(self, vmax: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Robot pairs (i < j) that could touch during the coming control step."""
        # Nobody moves faster than vmax within the step (contacts only share out
        # closing speeds); twice the slop covers pymunk's positional correction.
        slop = self.space.collision_slop
        reach = 2.0 * self.radius + 2.0 * vmax * dt + 2.0 * slop
        return _near_pairs(np.ascontiguousarray(self.positions), reach)

    def step(self, velocities: np.ndarray, dt: float, substeps: int) -> np.ndarray:
        """Advance one control step under commanded velocities.

        Args:
            velocities: (n, 2) commanded velocity of every robot, m/s.
            dt: Control period, s.
            substeps: pymunk steps in the period.

        Returns:
            (c, 2) sorted unique robot index pairs (i < j) that were in contact in
            any substep: touching in pymunk, or stopped from overlapping by the
            speculative pass.
        """
        self._check_index()
        h = dt / substeps
        vel = np.array(velocities, dtype=np.float64).reshape(self.n, 2)
        vmax = float(np.sqrt(vel[:, 0] ** 2 + vel[:, 1] ** 2).max(initial=0.0))
        pi, pj = self._candidates(vmax, dt)
        # Pairs may end a substep overlapping by half the slop: enough for pymunk
        # to see the contact, too little for its positional correction to act.
        overlap = 0.5 * self.space.collision_slop + 1e-6 * self.min_radius
        tol = 0.2 * overlap / h
        pos = self.positions
        found = []
        hit = np.zeros(pi.shape[0], dtype=np.bool_)
        self.sweeps = 0
        self._found_obstacles: list[np.ndarray] = []
        none_i = np.zeros(0, dtype=np.int64)
        none_f = np.zeros(0)
        oi, onx, ony, ogap, ohit = none_i, none_f, none_f, none_f, np.zeros(0, bool)
        for s in range(substeps):
            if s:
                self._read()
                pos, vel = self.positions, self.velocities
            if self.map is not None:
                # Obstacles within reach of this substep (the gaps move with
                # the robots: taken afresh at every substep).
                verts, starts, radii = self.map.packed
                oi, ok, onx, ony, ogap = obstacle_gaps(
                    np.ascontiguousarray(pos),
                    self.radii,
                    verts,
                    starts,
                    radii,
                    2.0 * vmax * h + 2.0 * self.space.collision_slop,
                )
                ohit = np.zeros(oi.shape[0], dtype=np.bool_)
            sweeps = _speculate(
                pos,
                vel,
                pi,
                pj,
                self.radii,
                overlap,
                h,
                tol,
                _MAX_SWEEPS,
                hit,
                oi,
                onx,
                ony,
                ogap,
                ohit,
            )
            if self.map is not None:
                self._found_obstacles.append(
                    np.stack([oi[ohit], ok[ohit]], axis=1).astype(np.intp)
                )
            self.sweeps += sweeps
            if s == 0 or sweeps:
                self._write_velocities(vel)
            self.space.step(h)
            found.append(self._contacts())
        self._read()
        if self.map is not None:
            both = np.concatenate(self._found_obstacles, axis=0)
            self.obstacle_contacts = (
                np.unique(both, axis=0) if both.shape[0] else both.reshape(0, 2)
            )
        found.append(np.stack([pi[hit], pj[hit]], axis=1).astype(np.intp))
        pairs = np.concatenate(found, axis=0)
        if pairs.shape[0] == 0:
            return pairs
        return np.unique(pairs, axis=0)
