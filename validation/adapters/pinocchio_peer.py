"""Pinocchio built from the URDF, joints mapped by name (docs/peers.md)."""

from __future__ import annotations

from pathlib import Path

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
      ``coupling="manual"`` instead builds Pinocchio with ``mimic=False``, sets
      each follower to ``m q_leader + o`` (chains of mimics resolved) and adds
      its column, times ``m``, into its leader's: for what Pinocchio 4.1's own
      mimic refuses (chains of mimics, continuous followers, a follower met
      before its leader).

    Beyond the protocol (for tests): ``floating_base=True`` adds Pinocchio's
    free-flyer ``root_joint`` (finite-screw's ``floating_base=True``), and the
    model may be given as URDF text instead of a path.
    """

    name = "pinocchio"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = True
    references = REFERENCES

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None, floating_base: bool = False,
                 coupling: str = "pin"):
        pin = self._pin = import_peer("pinocchio")
        text = (urdf_path if isinstance(urdf_path, str) and urdf_path.lstrip().startswith("<")
                else Path(urdf_path).read_text())
        if coupling not in ("pin", "manual"):
            raise ValueError(f"coupling must be 'pin' or 'manual', got {coupling!r}")
        self._followers = _mimic_tags(text) if mimic and coupling == "manual" else {}
        pin_mimic = mimic and coupling == "pin"
        model = self.model = (pin.buildModelFromXML(text, pin.JointModelFreeFlyer(), pin_mimic)
                              if floating_base else pin.buildModelFromXML(text, pin_mimic))
        self.data = model.createData()
        self._joint, self._all = {}, {}  # name -> pinocchio JointModel (with a coordinate / all)
        native = {}
        for i in range(1, model.njoints):  # joint 0 is the universe
            joint = model.joints[i]
            self._all[model.names[i]] = joint
            if joint.nq == 0 or model.names[i] in self._followers:
                continue  # a mimic follower: no coordinate of its own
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
        for f, (leader, _, _) in self._followers.items():
            if leader not in self._joint or self._all[f].nv != 1:
                raise ValueError(f"pinocchio: mimic follower {f!r} of {leader!r} is not a 1-DoF "
                                 "joint following a joint of q")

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
        for f, (leader, m, o) in self._followers.items():
            x, j = m * Q[:, self._q0[leader]] + o, self._all[f].idx_q
            if self._all[f].nq == 2:  # a continuous follower: (cos, sin)
                out[:, j], out[:, j + 1] = np.cos(x), np.sin(x)
            else:
                out[:, j] = x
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
            for f, (leader, m, _) in self._followers.items():
                out[n, :, self._v0[leader]] += m * J[:, self._all[f].idx_v]
        return out


def _mimic_tags(text: str) -> dict[str, tuple[str, float, float]]:
    """``{follower: (leader, multiplier, offset)}`` from ``<mimic>``, chains resolved to a
    leader that follows no one: ``q_f = m q_leader + o``."""
    import xml.etree.ElementTree as ET

    tags = {}
    for joint in ET.fromstring(text).findall("joint"):
        m = joint.find("mimic")
        if m is not None and joint.get("type") != "fixed":
            tags[joint.get("name")] = (m.get("joint"), float(m.get("multiplier", 1.0)),
                                       float(m.get("offset", 0.0)))
    out = {}
    for f in tags:
        leader, mult, off, seen = f, 1.0, 0.0, set()
        while leader in tags:
            if leader in seen:
                raise ValueError(f"pinocchio: mimic joints form a cycle through {leader!r}")
            seen.add(leader)
            nxt, m, o = tags[leader]
            mult, off, leader = mult * m, mult * o + off, nxt
        out[f] = (leader, mult, off)
    return out
