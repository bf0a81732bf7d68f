"""Error metrics between two systems, tolerances, and outlier attribution.

Quantities (per configuration the error is the max over frames / entries):

``fk_position``
    ``|p_a - p_b|`` in metres.
``fk_rotation``
    the geodesic angle of ``R_a^T R_b`` in radians.
``jacobian_world``, ``jacobian_local``, ``jacobian_local_world_aligned``
    ``max |J_a - J_b|`` over the 6 x nv entries (rows ``(v; w)``, so metres
    per radian and radians per radian are mixed, as in every peer).

Tolerances
----------
Between the two float64 systems (finite-screw, Pinocchio): ``1e-10`` for FK
and ``1e-9`` for Jacobians.  Both compose a few dozen rigid transforms in
float64, so ~1e-15 per operation times lever arms of a few metres lands near
1e-14; the tolerances leave room for long trees and near-half-turn poses
while still catching any real modelling difference (which is >= 1e-6).

A pair with pytorch-kinematics gets ``1e-5`` for every quantity.  Its parser
rounds every URDF offset (xyz, and the quaternion it builds from rpy) to
float32 before computing in float64.  The unit roundoff of float32 is
``u = 2^-24 ≈ 6e-8``, so each of ``k`` offsets moves the end by up to about
``u (|p_i| + |lever|)``: with ``k ≈ 10`` joints and lever arms of ``L ≈ 2 m``
the bound is ``k u L ≈ 1.2e-6`` m, and rotations drift ``k u ≈ 6e-7`` rad.
Measured on panda: 2.3e-7 m and 2.5e-7 (Jacobian); on tiago 1.8e-7.
``1e-5`` is ~8x the bound and ~40x the measurement, and still 4 orders below
any real error (a wrong axis or offset is >= 1e-3).

The CLI's ``--fk-tol`` / ``--jac-tol`` replace the float64 tolerances only.
The pytorch-kinematics tolerance is *not* scaled with them: it is set by
that peer's float32 parse, not by how exact finite-screw is asked to be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "QUANTITIES",
    "FK_QUANTITIES",
    "JACOBIAN_QUANTITIES",
    "FLOAT64_SYSTEMS",
    "FK_TOL",
    "JAC_TOL",
    "PK_TOL",
    "Tolerances",
    "Metrics",
    "position_error",
    "rotation_angle",
    "rotation_error",
    "jacobian_error",
    "summarize",
    "attribute_outliers",
]

FK_QUANTITIES = ("fk_position", "fk_rotation")
JACOBIAN_QUANTITIES = ("jacobian_world", "jacobian_local", "jacobian_local_world_aligned")
QUANTITIES = FK_QUANTITIES + JACOBIAN_QUANTITIES

# Systems that parse and compute in float64 end to end.
FLOAT64_SYSTEMS = frozenset({"finite-screw", "pinocchio"})

FK_TOL = 1e-10
JAC_TOL = 1e-9
PK_TOL = 1e-5


@dataclass(frozen=True)
class Tolerances:
    """The tolerance of each pair of systems for each quantity."""

    fk: float = FK_TOL          # float64 pairs, FK (m and rad)
    jacobian: float = JAC_TOL   # float64 pairs, Jacobians
    float32_peer: float = PK_TOL  # any pair with a float32-parsing peer

    def of(self, a: str, b: str, quantity: str) -> float:
        if a in FLOAT64_SYSTEMS and b in FLOAT64_SYSTEMS:
            return self.fk if quantity in FK_QUANTITIES else self.jacobian
        return self.float32_peer


def position_error(Ta: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """``(..., 4, 4)`` pairs -> ``(...)`` distance between the origins."""
    return np.linalg.norm(Ta[..., :3, 3] - Tb[..., :3, 3], axis=-1)


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Geodesic angle of rotation matrices ``(..., 3, 3)``, in ``[0, pi]``.

    ``atan2(|axial part|, cos part)`` with ``sin(th) = |vee(R - R^T)| / 2``
    and ``cos(th) = (trace R - 1) / 2``: unlike ``arccos`` of the trace, it
    keeps full relative accuracy near 0 (where the errors live) and is
    well-conditioned near pi as well.
    """
    axial = np.stack([R[..., 2, 1] - R[..., 1, 2],
                      R[..., 0, 2] - R[..., 2, 0],
                      R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    s = 0.5 * np.linalg.norm(axial, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def rotation_error(Ta: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """``(..., 4, 4)`` pairs -> ``(...)`` angle of ``R_a^T R_b``."""
    Ra, Rb = Ta[..., :3, :3], Tb[..., :3, :3]
    return rotation_angle(np.swapaxes(Ra, -1, -2) @ Rb)


def jacobian_error(Ja: np.ndarray, Jb: np.ndarray) -> np.ndarray:
    """``(N, 6, nv)`` pairs -> ``(N,)`` max abs entry difference."""
    d = np.abs(Ja - Jb).reshape(Ja.shape[0], -1)
    return d.max(axis=1) if d.shape[1] else np.zeros(Ja.shape[0])


@dataclass(frozen=True)
class Metrics:
    configs: int
    max_error: float
    median_error: float
    p99_error: float
    worst_config: int


def summarize(errors: np.ndarray) -> Metrics:
    """Max, median and 99th percentile of per-configuration errors.

    A NaN (a system returned NaN) counts as an infinite error, so it can
    never pass a tolerance test.
    """
    e = np.asarray(errors, dtype=np.float64)
    e = np.where(np.isnan(e), np.inf, e)
    return Metrics(configs=int(e.size), max_error=float(e.max()),
                   median_error=float(np.median(e)),
                   # 'higher': an actual sample, never inf - inf = nan
                   p99_error=float(np.percentile(e, 99, method="higher")),
                   worst_config=int(np.argmax(e)))


def attribute_outliers(agrees: dict[frozenset, bool]) -> dict[frozenset, str | None]:
    """Name the system to blame, from the agreement of the three pairs.

    ``agrees`` maps each pair ``frozenset({a, b})`` of one robot x quantity to
    whether it is within tolerance.  If exactly three systems were compared,
    one pair agrees and the two pairs with the third system both disagree,
    the third system is the outlier: both of its pairs name it.  Every other
    pattern (all agree, all disagree, fewer than three pairs) blames no one.
    """
    out = {pair: None for pair in agrees}
    systems = set().union(*agrees) if agrees else set()
    if len(agrees) != 3 or len(systems) != 3:
        return out
    for pair, ok in agrees.items():
        if not ok:
            continue
        (third,) = systems - pair
        others = [p for p in agrees if third in p]
        if all(not agrees[p] for p in others):
            for p in others:
                out[p] = third
    return out
