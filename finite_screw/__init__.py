"""finite-screw: robot kinematics with the algebra of finite screws.

The layers, bottom up (docs/model.md): ``errors``; the algebra (``screw``:
:class:`FiniteScrew` and the triangle product, ``algebra``); ``model``
(:data:`KINDS`, :class:`KinematicTree`, :class:`Model`, :func:`build_model`);
``settings``; the readers (``finite_screw.io``); the evaluators
(``finite_screw.evaluators``: numpy, numba, torch); :class:`Robot`; then the
front ends (``robots``, ``torch_backend``, ``compat``, ``cli``) and the harness
``finite_screw.validation``. Importing this package needs numpy alone.

Conventions (listed at a glance in docs/conventions.md; derived there and in
docs/chains.md and docs/jacobians.md):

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
    FileFormatError,
    MJCFError,
    SDFError,
    URDFError,
)
from .model import KINDS, REFERENCES, JointInfo, KinematicTree, Model, build_model
from .robot import Robot
from .screw import HALF_TURN_TOL, FiniteScrew, triangle
from .settings import get_backend, iter_chunks, max_output_bytes, set_backend, set_max_output_bytes

__version__ = "0.1.0"

__all__ = [
    "FiniteScrew",
    "HALF_TURN_TOL",
    "JointInfo",
    "KINDS",
    "KinematicTree",
    "Model",
    "REFERENCES",
    "Robot",
    "build_model",
    "get_backend",
    "max_output_bytes",
    "set_backend",
    "set_max_output_bytes",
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
    "FileFormatError",
    "MJCFError",
    "SDFError",
    "URDFError",
    "__version__",
]
