"""The pymunk world: robot bodies, commanded velocities, substeps, contacts.

This is the only module of segswarm that calls pymunk. Robots are dynamic circle
bodies with infinite moment, no gravity, friction or elasticity. Their velocity is
*commanded*: it is written before every substep, so pymunk only resolves contacts
(kinematics q' = u). Bulk reads and writes go through :mod:`pymunk.batch`.

The space is built fresh by every :class:`World` (one per episode), because pymunk
caches contact state between steps. Static obstacles (segments, polygons) can be
added to the same space later without touching the robot code.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

_COLLISION_BIAS = 1e-8
_POS_VEL = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_VEL = pb.BodyFields.VELOCITY
_ARB = (
    pb.ArbiterFields.BODY_A_ID
    | pb.ArbiterFields.BODY_B_ID
    | pb.ArbiterFields.CONTACT_COUNT
)


class World:
    """A pymunk space of n disc robots whose velocities are commanded.

    Args:
        positions: (n, 2) initial positions, m.
        radius: Robot disc radius, m.
        collision_slop: pymunk's allowed overlap, m.
    """

    def __init__(
        self, positions: np.ndarray, radius: float, collision_slop: float
    ) -> None:
        self.n = int(positions.shape[0])
        self.radius = float(radius)
        self.space = pymunk.Space()
        self.space.collision_slop = float(collision_slop)
        self.space.gravity = (0.0, 0.0)
        # Commanded velocities are rewritten every substep, so pymunk's contact
        # impulses never act on motion; overlaps are undone only by its positional
        # bias. pymunk's default bias leaves 0.18% of an overlap after a second;
        # 1e-8 closes most of it within two substeps of 0.05 s.
        self.space.collision_bias = _COLLISION_BIAS
        self._bodies: list[pymunk.Body] = []
        for x, y in positions:
            body = pymunk.Body(1.0, float("inf"))
            body.position = (float(x), float(y))
            shape = pymunk.Circle(body, self.radius)
            shape.friction = 0.0
            shape.elasticity = 0.0
            self.space.add(body, shape)
            self._bodies.append(body)
        self._index_bodies()
        self._vel_native = np.zeros((self.n, 2), dtype=np.float64)
        self.positions = np.array(positions, dtype=np.float64)
        self.velocities = np.zeros((self.n, 2), dtype=np.float64)

    def _index_bodies(self) -> None:
        # pymunk.batch reads bodies in its native order; map it to robot index.
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        native_ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).copy()
        robot_of_id = {b.id: i for i, b in enumerate(self._bodies)}
        self._native_to_robot = np.array(
            [robot_of_id[int(i)] for i in native_ids], dtype=np.intp
        )
        self._robot_to_native = np.argsort(self._native_to_robot)
        self._sorted_ids = np.sort(native_ids)
        self._robot_of_sorted = np.array(
            [robot_of_id[int(i)] for i in self._sorted_ids], dtype=np.intp
        )
        # Separate buffers: one that pymunk fills on reads, one that wraps our
        # velocity array for writes (a Buffer given set_float_buf keeps it).
        self._buf = pb.Buffer()
        self._wbuf = pb.Buffer()

    def __getstate__(self) -> dict[str, object]:
        # cffi buffers and body-pointer maps don't pickle; rebuilt on load.
        keep = (
            "n",
            "radius",
            "space",
            "_bodies",
            "_vel_native",
            "positions",
            "velocities",
        )
        return {k: self.__dict__[k] for k in keep}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._index_bodies()

    def _read(self) -> None:
        self._buf.clear()
        pb.get_space_bodies(self.space, _POS_VEL, self._buf)
        data = np.frombuffer(self._buf.float_buf(), dtype=np.float64).reshape(self.n, 4)
        self.positions = data[self._robot_to_native, 0:2].copy()
        self.velocities = data[self._robot_to_native, 2:4].copy()

    def _contacts(self) -> np.ndarray:
        self._buf.clear()
        pb.get_space_arbiters(self.space, _ARB, self._buf)
        ints = np.frombuffer(self._buf.int_buf(), dtype=np.uintp).reshape(-1, 3)
        ints = ints[ints[:, 2] > 0]
        if ints.shape[0] == 0:
            return np.zeros((0, 2), dtype=np.intp)
        a = self._robot_of_sorted[np.searchsorted(self._sorted_ids, ints[:, 0])]
        b = self._robot_of_sorted[np.searchsorted(self._sorted_ids, ints[:, 1])]
        return np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)

    def step(self, velocities: np.ndarray, dt: float, substeps: int) -> np.ndarray:
        """Advance one control step under commanded velocities.

        Args:
            velocities: (n, 2) commanded velocity of every robot, m/s.
            dt: Control period, s.
            substeps: pymunk steps in the period.

        Returns:
            (c, 2) sorted unique robot index pairs (i < j) that were in contact in
            any substep.
        """
        self._vel_native[:] = velocities[self._native_to_robot]
        self._wbuf.set_float_buf(self._vel_native)
        h = dt / substeps
        pairs = []
        for _ in range(substeps):
            pb.set_space_bodies(self.space, _VEL, self._wbuf)
            self.space.step(h)
            pairs.append(self._contacts())
        self._read()
        allp = np.concatenate(pairs, axis=0)
        if allp.shape[0] == 0:
            return allp
        return np.unique(allp, axis=0)
