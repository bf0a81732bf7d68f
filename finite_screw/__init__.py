"""finite-screw: robot kinematics with the algebra of finite screws.

Conventions (stated once, here and in the README):

- Instantaneous screws (twists) are ``(w; v)``, angular part first, in the
  fixed (space) frame; ``v`` is the velocity of the body point at the origin
  (paper Eq. 6).
- ``a.then(b)`` is the screw triangle product ``a △ b``: ``a`` is applied
  first, so ``T(a △ b) = T(b) @ T(a)`` (paper Eq. 8, 13).
- Jacobians handed to users have rows ``(v; w)``, as in Pinocchio.
"""

from .algebra import cross, hat, rate_from_twist, twist_from_rate
from .errors import (
    FrameNotFoundError,
    HalfTurnError,
    InvalidInputError,
    JointNotFoundError,
    NotFoundError,
    RobotDataNotFoundError,
    RobotNotFoundError,
    URDFError,
)

from .robot import REFERENCES, JointInfo, Robot
from .screw import HALF_TURN_TOL, FiniteScrew, triangle

__version__ = "0.1.0"


def iter_chunks(method, q, chunk: int = 10_000, **kwargs):
    """Stream a large batch through ``robot.forward_kinematics`` or
    ``robot.jacobian``: yields ``(start, result)`` for ``q[start:start+chunk]``
    (``q`` flattened to ``(B, nq)``), so one chunk's result is alive at a time."""
    from ._kernels import iter_chunks as _iter_chunks  # numba, when present, loads only here

    return _iter_chunks(method, q, chunk, **kwargs)

__all__ = [
    "FiniteScrew",
    "HALF_TURN_TOL",
    "JointInfo",
    "REFERENCES",
    "Robot",
    "cross",
    "hat",
    "iter_chunks",
    "rate_from_twist",
    "triangle",
    "twist_from_rate",
    "FrameNotFoundError",
    "HalfTurnError",
    "InvalidInputError",
    "JointNotFoundError",
    "NotFoundError",
    "RobotDataNotFoundError",
    "RobotNotFoundError",
    "URDFError",
    "__version__",
]
