"""Adapters as a third party would write them, for the tests (``--peers tests_module:Class``).

They are loaded by ``module:Class`` spec, exactly as a user's adapter is; the
harness must treat them like its own.
"""

from __future__ import annotations

import numpy as np

from finite_screw.validation.adapters import FiniteScrewAdapter, PinocchioAdapter


class ShiftedPinocchio(PinocchioAdapter):
    """Pinocchio with every pose moved 1 mm along x: a planted FK fault, same name."""

    name = "pinocchio"

    def fk(self, Q, frames):
        T = super().fk(Q, frames)
        T[..., 0, 3] += 1e-3
        return T


class OffsetJoint(FiniteScrewAdapter):
    """A 'user library' whose first joint carries a 1e-6 rad offset: a wrong model."""

    name = "offset-joint"
    OFFSET = 1e-6

    def _own_q(self, Q):
        Q = super()._own_q(Q).copy()
        Q[:, 0] += self.OFFSET
        return Q


class Raises(FiniteScrewAdapter):
    name = "raises"

    def jacobian(self, Q, frame, reference):
        raise RuntimeError("this adapter has no Jacobian today")


class WrongShape(FiniteScrewAdapter):
    name = "wrong-shape"

    def fk(self, Q, frames):
        return super().fk(Q, frames)[:, :, :3, :]


class ReturnsNaN(FiniteScrewAdapter):
    name = "returns-nan"

    def jacobian(self, Q, frame, reference):
        J = super().jacobian(Q, frame, reference)
        J[..., 0, 0] = np.nan
        return J


class NotRigid(FiniteScrewAdapter):
    """What Pinocchio 4.1 returns for <axis/> without xyz: cos(q) I as the 'rotation'."""

    name = "not-rigid"

    def fk(self, Q, frames):
        T = super().fk(Q, frames)
        T[..., :3, :3] *= 0.5
        return T


class Segfaults(FiniteScrewAdapter):
    """Kills its own process on load, as mj_jacBody does on an nv = 0 model."""

    name = "segfaults"

    def __init__(self, path, **kw):
        import os
        import signal

        super().__init__(path, **kw)
        if "planar_2r" in str(path):
            os.kill(os.getpid(), signal.SIGSEGV)


class Unsupported2R(FiniteScrewAdapter):
    name = "picky"
    formats = ("sdf",)


class BadClass(FiniteScrewAdapter):
    name = "bad-class"
    tolerance_class = "float16"


class Hangs(FiniteScrewAdapter):
    """Never returns on planar_2r: a hung peer."""

    name = "hangs"

    def __init__(self, path, **kw):
        import time

        super().__init__(path, **kw)
        if "planar_2r" in str(path):
            time.sleep(600)
