"""The pymunk world: robot bodies, commanded velocities, substeps, contacts.

This is the only module of segswarm that calls pymunk. Robots are dynamic circle
bodies of unit mass with infinite moment, no gravity, friction or elasticity.

One control step of period dt, in ``substeps`` pymunk steps of h = dt/substeps:

1. Every robot's velocity is set to its command, once per control step. A robot
   that touches nothing keeps it: it moves exactly ``v * dt`` (q' = u).
2. Before each substep, a *speculative contact* pass (compiled:
   :mod:`segswarm.sim.speculation`) takes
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

import threading

import numpy as np
import pymunk
import pymunk.batch as pb

from segswarm.sim.obstacles import Map, Obstacle, Polygon, Segment, obstacle_gaps
from segswarm.sim.speculation import near_pairs, robot_contacts, speculate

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
        if self.map is not None:
            # pymunk keeps recently separated pairs cached with no contact points.
            live = ints[ints[:, 2] > 0]
            if live.shape[0]:
                self._found_obstacles.append(self._obstacle_pairs(live))
        # Contacts with bodies that are not robots (obstacles) are not reported.
        return robot_contacts(ints, self._sorted_ids, self._robot_of_sorted)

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
        return near_pairs(np.ascontiguousarray(self.positions), reach)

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
            sweeps = speculate(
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
