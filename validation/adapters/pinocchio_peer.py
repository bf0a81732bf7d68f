"""Pinocchio built from the URDF, joints mapped by name (docs/peers.md)."""

from __future__ import annotations

import numpy as np

from .base import REFERENCES, Adapter, import_peer, q_width, v_width

__all__ = ["PinocchioAdapter"]

# Pinocchio joint model short names -> canonical kind. Unaligned variants
# appear when the URDF axis is not a coordinate axis.
_PIN_TYPES = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous",
    "JointModelRUBZ": "continuous", "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelFreeFlyer": "floating",
    "JointModelPlanar": "planar",
    "JointModelSpherical": "ball",
}


class PinocchioAdapter(Adapter):
    """Conversions to Pinocchio's own ``q``:

    - continuous joint: one angle -> ``(cos, sin)`` (Pinocchio nq=2, nv=1);
    - free-flyer and spherical: ``[x y z] qx qy qz qw``, the canonical order;
    - planar: ``x y theta`` -> ``x y cos sin``;
    - ``mimic=True``: a follower is a ``JointModelMimic`` with nq = nv = 0;
      Pinocchio adds the follower's motion (times the multiplier) into the
      leader's Jacobian column, so the follower has no column of its own.
    """

    name = "pinocchio"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = True
    references = REFERENCES

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        pin = self._pin = import_peer("pinocchio")
        model = self.model = pin.buildModelFromUrdf(str(urdf_path), mimic=mimic)
        self.data = model.createData()
        self._joint = {}  # name -> pinocchio JointModel
        native = {}
        for i in range(1, model.njoints):  # joint 0 is the universe
            joint = model.joints[i]
            if joint.nq == 0:  # a mimic follower: no coordinate of its own
                continue
            kind = joint.shortname()
            if kind not in _PIN_TYPES:
                raise ValueError(f"pinocchio: joint {model.names[i]!r} has unsupported type {kind}")
            native[model.names[i]] = _PIN_TYPES[kind]
            self._joint[model.names[i]] = joint
        self._adopt_order(native, joint_names)
        self.frame_names = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        self._refs = {"world": pin.ReferenceFrame.WORLD, "local": pin.ReferenceFrame.LOCAL,
                      "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}
        self.lower = np.full(self.nq, -np.inf)
        self.upper = np.full(self.nq, np.inf)
        for name, kind in zip(self.joint_names, self.joint_types):
            if kind in ("revolute", "prismatic"):
                j, k = self._joint[name].idx_q, self._q0[name]
                self.lower[k] = model.lowerPositionLimit[j]
                self.upper[k] = model.upperPositionLimit[j]
        # Canonical v column -> Pinocchio v column, for the Jacobians.
        self._v_index = np.array([self._joint[n].idx_v + k
                                  for n, t in zip(self.joint_names, self.joint_types)
                                  for k in range(v_width(t))], dtype=int)

    def frame_id(self, frame: str) -> int:
        # getFrameId answers nframes for an unknown name instead of raising.
        fid = self.model.getFrameId(frame, self._pin.FrameType.BODY)
        if fid >= self.model.nframes:
            raise KeyError(f"pinocchio: unknown frame {frame!r}")
        return fid

    def pin_q(self, Q: np.ndarray) -> np.ndarray:
        """Canonical ``(N, nq)`` -> Pinocchio's ``(N, model.nq)``."""
        Q = self._check_Q(Q)
        out = np.zeros((Q.shape[0], self.model.nq))
        for name, kind in zip(self.joint_names, self.joint_types):
            j, k = self._joint[name].idx_q, self._q0[name]
            if kind == "continuous":
                out[:, j], out[:, j + 1] = np.cos(Q[:, k]), np.sin(Q[:, k])
            elif kind == "planar":
                out[:, j:j + 2] = Q[:, k:k + 2]
                out[:, j + 2], out[:, j + 3] = np.cos(Q[:, k + 2]), np.sin(Q[:, k + 2])
            else:  # revolute, prismatic (1 value), floating (7) or ball (4): same order
                w = q_width(kind)
                out[:, j:j + w] = Q[:, k:k + w]
        return out

    def fk(self, Q, frames):
        pin, model, data = self._pin, self.model, self.data
        fids = [self.frame_id(f) for f in frames]
        Qp = self.pin_q(Q)
        out = np.empty((Qp.shape[0], len(fids), 4, 4))
        for n, q in enumerate(Qp):
            pin.framesForwardKinematics(model, data, q)
            for k, fid in enumerate(fids):
                out[n, k] = data.oMf[fid].homogeneous
        return out

    def jacobian(self, Q, frame, reference):
        self._check_reference(reference)
        pin, model, data = self._pin, self.model, self.data
        fid, ref = self.frame_id(frame), self._refs[reference]
        Qp = self.pin_q(Q)
        out = np.empty((Qp.shape[0], 6, self.nv))
        for n, q in enumerate(Qp):
            J = pin.computeFrameJacobian(model, data, q, fid, ref)
            out[n] = J[:, self._v_index]
        return out
