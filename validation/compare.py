"""Error metrics between two systems, tolerances, and outlier attribution.

Quantities (per configuration the error is the max over frames / entries):

``fk_position``
    ``|p_a - p_b|`` in metres.
``fk_rotation``
    the geodesic angle of ``R_a^T R_b`` in radians.
``jacobian_world``, ``jacobian_local``, ``jacobian_local_world_aligned``
    ``max |J_a - J_b|`` over the 6 x nv entries (rows ``(v; w)``, so metres
    per radian and radians per radian are mixed, as in every peer).

Tolerances (the one place they are set)
---------------------------------------
Each system declares a *tolerance class* (``tolerance_class``, see
``validation.adapters.base``); :data:`TOLERANCE_CLASSES` gives its numbers and
a pair is held to the looser of its two systems' classes.

``float64`` (finite-screw, Pinocchio, MuJoCo, Drake): ``1e-10`` for FK and
``1e-9`` for Jacobians.  Each composes a few dozen rigid transforms in
float64, so ~1e-15 per operation times lever arms of a few metres lands near
1e-14; the tolerances leave room for long trees and near-half-turn poses
while still catching any real modelling difference (which is >= 1e-6).

``float32-parse`` (pytorch-kinematics): ``1e-5`` for every quantity.  Its
parser rounds every URDF offset (xyz, and the quaternion it builds from rpy)
to float32 before computing in float64.  The unit roundoff of float32 is
``u = 2^-24 ≈ 6e-8``, so each of ``k`` offsets moves the end by up to about
``u (|p_i| + |lever|)``: with ``k ≈ 10`` joints and lever arms of ``L ≈ 2 m``
the bound is ``k u L ≈ 1.2e-6`` m, and rotations drift ``k u ≈ 6e-7`` rad.
Measured on panda: 2.3e-7 m and 2.5e-7 (Jacobian); on tiago 1.8e-7.
``1e-5`` is ~8x the bound and ~40x the measurement, and still 4 orders below
any real error (a wrong axis or offset is >= 1e-3).

The CLI's ``--fk-tol`` / ``--jac-tol`` replace the float64 numbers only; the
``float32-parse`` class is set by that peer's parse, not by how exact
finite-screw is asked to be.

Outliers
--------
:func:`find_outliers`: with three or more systems, the largest group that
agrees pairwise, if it is a strict majority and the only such group, is
right; every system outside it is named.  Faults that need no vote (a
non-finite value, a pose that is not rigid, a wrong shape) are found by
:func:`check_poses` / :func:`check_array` and attributed by the harness to the
system that returned them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "QUANTITIES",
    "FK_QUANTITIES",
    "JACOBIAN_QUANTITIES",
    "FLOAT64_SYSTEMS",
    "TOLERANCE_CLASSES",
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
    "find_outliers",
    "check_poses",
    "check_array",
    "RIGID_TOL",
]

FK_QUANTITIES = ("fk_position", "fk_rotation")
JACOBIAN_QUANTITIES = ("jacobian_world", "jacobian_local", "jacobian_local_world_aligned")
QUANTITIES = FK_QUANTITIES + JACOBIAN_QUANTITIES

FK_TOL = 1e-10
JAC_TOL = 1e-9
PK_TOL = 1e-5

#: Tolerance class -> quantity kind -> tolerance. Quantities of kind "fk" use
#: the first column, every derivative ("jacobian", and later "second_order")
#: the second.
TOLERANCE_CLASSES = {
    "float64": {"fk": FK_TOL, "jacobian": JAC_TOL},
    "float32-parse": {"fk": PK_TOL, "jacobian": PK_TOL},
}
#: The built-in systems that parse and compute in float64 end to end.
FLOAT64_SYSTEMS = frozenset({"finite-screw", "pinocchio", "mujoco", "drake"})
#: How far ``R^T R`` may be from I before a pose is "not a rigid transform":
#: far above any float32 roundoff, far below the cos(q) I of a zero axis.
RIGID_TOL = 1e-4


@dataclass(frozen=True)
class Tolerances:
    """The tolerance of each pair of systems for each quantity.

    ``classes`` maps a system name to its tolerance class; a name not in it is
    ``float64`` when it is in :data:`FLOAT64_SYSTEMS` or declares nothing
    else (the harness fills ``classes`` from each adapter's
    ``tolerance_class``).
    """

    fk: float = FK_TOL          # float64 class, FK (m and rad)
    jacobian: float = JAC_TOL   # float64 class, Jacobians
    float32_peer: float = PK_TOL  # the float32-parse class, every quantity
    classes: tuple = (("pytorch-kinematics", "float32-parse"),)

    def class_of(self, system: str) -> str:
        return dict(self.classes).get(system, "float64")

    def table(self) -> dict:
        """Class -> kind -> tolerance, with the CLI's overrides applied."""
        table = {c: dict(v) for c, v in TOLERANCE_CLASSES.items()}
        table["float64"] = {"fk": self.fk, "jacobian": self.jacobian}
        table["float32-parse"] = {"fk": self.float32_peer, "jacobian": self.float32_peer}
        return table

    def of_kind(self, a: str, b: str, kind: str) -> float:
        """The pair's tolerance for a quantity of ``kind`` ("fk", "jacobian"): the looser class."""
        table = self.table()
        return max(table[self.class_of(s)][kind] for s in (a, b))

    def of(self, a: str, b: str, quantity: str) -> float:
        return self.of_kind(a, b, "fk" if quantity in FK_QUANTITIES else "jacobian")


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


def find_outliers(agrees: dict[frozenset, bool]) -> set[str]:
    """The systems outside the unique strict-majority group that agrees pairwise.

    ``agrees`` maps each compared pair ``frozenset({a, b})`` of one robot x
    quantity to whether it is within tolerance.  Fewer than three systems:
    nobody can be outvoted.  Two maximal groups of the same majority size
    (e.g. a~b, b~c, a!~c): ambiguous, nobody is named.
    """
    systems = sorted(set().union(*agrees)) if agrees else []
    if len(systems) < 3:
        return set()
    from itertools import combinations

    def agree(a, b):
        return agrees.get(frozenset((a, b)), True)  # an uncompared pair cannot accuse

    for size in range(len(systems), len(systems) // 2, -1):  # strict majority: > n / 2
        groups = [g for g in combinations(systems, size)
                  if all(agree(a, b) for a, b in combinations(g, 2))]
        if len(groups) == 1:
            return set(systems) - set(groups[0])
        if len(groups) > 1:
            return set()
    return set()


def attribute_outliers(agrees: dict[frozenset, bool]) -> dict[frozenset, str | None]:
    """Per pair, the outlier it implicates (see :func:`find_outliers`), or None.

    A pair that agrees implicates no one; a disagreeing pair names its member
    that the majority outvoted (both, comma-separated, if both were).
    """
    out_set = find_outliers(agrees)
    out = {}
    for pair, ok in agrees.items():
        named = sorted(pair & out_set)
        out[pair] = None if ok or not named else ",".join(named)
    return out


def check_array(x, shape: tuple, what: str) -> str | None:
    """A fault message if ``x`` is not a finite float array of ``shape``, else None."""
    try:
        x = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        return f"{what}: not a float array ({exc})"
    if x.shape != tuple(shape):
        return f"{what}: shape {x.shape}, expected {tuple(shape)}"
    bad = ~np.isfinite(x)
    if bad.any():
        return f"{what}: {int(bad.sum())} non-finite value(s)"
    return None


def check_poses(T, shape: tuple, frames, what: str = "fk") -> str | None:
    """:func:`check_array`, then that every pose is a rigid transform.

    ``R^T R = I`` within :data:`RIGID_TOL`, ``det R > 0`` and the last row
    ``0 0 0 1``.  Pinocchio 4.1 reading ``<axis/>`` without ``xyz`` as a zero
    axis returns ``cos(q) I`` as a rotation: caught here, without a vote.
    """
    msg = check_array(T, shape, what)
    if msg:
        return msg
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    det = np.linalg.det(R)
    row = np.abs(T[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
    bad = (ortho > RIGID_TOL) | (det <= 0) | (row > RIGID_TOL)
    if bad.any():
        n, k = np.argwhere(bad)[0]
        return (f"{what}: pose of frame {frames[k]!r} is not a rigid transform "
                f"(|R^T R - I| = {ortho[n, k]:.2e}, det R = {det[n, k]:.3g}) "
                f"at configuration {n}")
    return None
