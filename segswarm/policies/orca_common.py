"""What both ORCA backends share: the tolerances and the checks of their inputs.

The numpy solver (:mod:`segswarm.policies.orca`) and the compiled kernel
(:mod:`segswarm.policies.orca_kernel`) run the same construction, so they must
agree on when two lines are parallel, when two robots coincide and how far
apart coincident robots are taken to be. The values are the compiled kernel's,
the default backend that every recorded trajectory was made with.

The kernel receives them as arguments rather than reading them as globals:
numba freezes a global's value into its on-disk cache, which would not notice
a change made here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: ``|det(d_i, d_j)|`` at or below this treats two unit directions as parallel.
PARALLEL_EPS = 1e-9
#: Squared centre distance below which two robots count as coincident.
COINCIDENT_SQ = 1e-24
#: Centre offset (along +-x) substituted for two coincident robots.
COINCIDENT_SEP = 1e-6
#: Norms below this are treated as zero.
TINY = 1e-12


@dataclass(frozen=True)
class OrcaInputs:
    """Checked ORCA inputs, as float64 / int64 arrays.

    Attributes:
        positions: (n, 2) robot centres.
        velocities: (n, 2) current velocities.
        neighbors: (n, k) neighbour indices, -1 padding.
        radius: (n,) robot radii.
        responsibility: (n, k) share of avoidance against each neighbour.
        time_horizon: tau, s.
        dt: Control period, s.
    """

    positions: FloatArray
    velocities: FloatArray
    neighbors: IntArray
    radius: FloatArray
    responsibility: FloatArray
    time_horizon: float
    dt: float


def per_robot(value: float | npt.ArrayLike, n: int, name: str) -> FloatArray:
    """Broadcast a scalar or ``(n,)`` parameter to a float64 ``(n,)`` array."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},)")
    return arr


def check_orca_inputs(
    positions: npt.ArrayLike,
    velocities: npt.ArrayLike,
    neighbors: npt.ArrayLike,
    radius: float | npt.ArrayLike,
    time_horizon: float,
    dt: float,
    responsibility: float | npt.ArrayLike,
) -> OrcaInputs:
    """Validate and normalise the inputs of either backend.

    Raises:
        ValueError: on non-positive ``time_horizon``/``dt``, mis-shaped arrays,
            a neighbour index ``>= n`` or a mis-shaped ``radius`` or
            ``responsibility``.
    """
    if time_horizon <= 0.0 or dt <= 0.0:
        raise ValueError("time_horizon and dt must be positive")
    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    n = pos.shape[0]
    if pos.shape != (n, 2) or vel.shape != (n, 2):
        raise ValueError(
            "positions and velocities must both have shape (n, 2): got "
            f"{pos.shape} and {vel.shape}"
        )
    nbr = np.asarray(neighbors, dtype=np.int64)
    if nbr.ndim != 2 and nbr.size == 0:
        nbr = np.zeros((n, 0), dtype=np.int64)
    if nbr.ndim != 2 or nbr.shape[0] != n:
        raise ValueError(f"neighbors must have shape ({n}, k): got {nbr.shape}")
    k = nbr.shape[1]
    if k and nbr.max() >= n:
        raise ValueError("neighbour index out of range")
    resp = np.asarray(responsibility, dtype=np.float64)
    if resp.ndim and resp.shape != (n, k):
        raise ValueError(f"responsibility must be a scalar or have shape ({n}, {k})")
    return OrcaInputs(
        positions=pos,
        velocities=vel,
        neighbors=nbr,
        radius=per_robot(radius, n, "radius"),
        responsibility=np.broadcast_to(resp, (n, k)),
        time_horizon=float(time_horizon),
        dt=float(dt),
    )


__all__ = [
    "COINCIDENT_SEP",
    "COINCIDENT_SQ",
    "PARALLEL_EPS",
    "TINY",
    "OrcaInputs",
    "check_orca_inputs",
    "per_robot",
]
