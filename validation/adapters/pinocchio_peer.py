"""Pinocchio built from the URDF, joints mapped by name (docs/peers.md).

Every call the validation makes into Pinocchio is here:

- :class:`PinocchioAdapter`: the protocol (``fk``, ``jacobian``), and for the
  benchmarks the library's own loops (:meth:`~PinocchioAdapter.fk_loop`,
  :meth:`~PinocchioAdapter.jacobian_loop`, :meth:`~PinocchioAdapter.native_loops`);
- :class:`PinocchioSecondOrder`: J-dot, accelerations and kinematic Hessians in
  finite-screw's layout (the second-order sweep, its benchmark and tests);
- :func:`mjcf_agreement` and :class:`PinocchioURDFPoses`: Pinocchio's MJCF and
  URDF readers in the corpus sweep.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .base import REFERENCES, Adapter, Unsupported, import_peer, q_width, short_reason, v_width

__all__ = ["PinocchioAdapter", "PinocchioClosedLoops", "PinocchioSecondOrder", "PinocchioURDFPoses", "SECOND_ORDER_QUANTITIES",
           "mjcf_agreement", "pinocchio_kind"]

#: The quantities :class:`PinocchioSecondOrder` answers.
SECOND_ORDER_QUANTITIES = ("jacobian_dot", "acceleration", "classical_acceleration", "hessian")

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


def pinocchio_kind(joint_model, name: str = "?") -> str:
    """The canonical kind (``finite_screw.model.KINDS``) of a Pinocchio ``JointModel``
    (joint ``name``); ``ValueError`` naming the joint and its type for one the harness
    does not map."""
    short = joint_model.shortname()
    if short not in _PIN_TYPES:
        raise ValueError(f"pinocchio: joint {name!r} has unsupported type {short}")
    return _PIN_TYPES[short]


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

    Beyond the protocol: ``floating_base=True`` adds Pinocchio's free-flyer
    ``root_joint`` (finite-screw's ``floating_base=True``), the model may be given
    as URDF text instead of a path, and ``pin`` / ``model`` / ``data`` are the
    ``pinocchio`` module and the built model and data. The benchmarks time
    Pinocchio's own loops through :meth:`native_configurations`,
    :meth:`fk_loop`, :meth:`jacobian_loop` and :meth:`native_loops`.
    """

    name = "pinocchio"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = True
    references = REFERENCES

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None, floating_base: bool = False,
                 coupling: str = "pin"):
        pin = self.pin = import_peer("pinocchio")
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
            native[model.names[i]] = pinocchio_kind(joint, model.names[i])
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
        """Pinocchio's id of body frame ``frame``; ``KeyError`` for an unknown one."""
        # getFrameId answers nframes for an unknown name instead of raising.
        fid = self.model.getFrameId(frame, self.pin.FrameType.BODY)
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
        pin, model, data = self.pin, self.model, self.data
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
        pin, model, data = self.pin, self.model, self.data
        fid, ref = self.frame_id(frame), self._refs[reference]
        Qp = self.pin_q(Q)
        out = np.empty((Qp.shape[0], 6, self.nv))
        for n, q in enumerate(Qp):
            J = pin.computeFrameJacobian(model, data, q, fid, ref)
            out[n] = J[:, self._v_index]
            for f, (leader, m, _) in self._followers.items():
                out[n, :, self._v0[leader]] += m * J[:, self._all[f].idx_v]
        return out

    # The library's own loops, for the benchmarks ---------------------------------

    def native_configurations(self, Q) -> list[np.ndarray]:
        """Canonical ``(N, nq)`` -> Pinocchio's configurations, one contiguous array each
        (converted once, before a loop is timed)."""
        return [np.ascontiguousarray(q) for q in self.pin_q(Q)]

    def fk_loop(self, P, read_pose_of: str | None = None):
        """A zero-argument callable: ``framesForwardKinematics`` over the configurations
        ``P`` (:meth:`native_configurations`), and with ``read_pose_of`` one pose read
        (``oMf[frame].homogeneous``) per configuration."""
        model, data, fFK = self.model, self.data, self.pin.framesForwardKinematics
        if read_pose_of is not None:
            oMf, fid = data.oMf, self.frame_id(read_pose_of)

            def call():
                for q in P:
                    fFK(model, data, q)
                    oMf[fid].homogeneous
        else:
            def call():
                for q in P:
                    fFK(model, data, q)
        return call

    def jacobian_loop(self, P, frame: str, reference: str = "local_world_aligned"):
        """A zero-argument callable: ``computeFrameJacobian`` of ``frame`` in ``reference``
        over the configurations ``P`` (:meth:`native_configurations`)."""
        model, data, cFJ = self.model, self.data, self.pin.computeFrameJacobian
        fid, ref = self.frame_id(frame), self._refs[reference]

        def call():
            for q in P:
                cFJ(model, data, q, fid, ref)
        return call

    def native_loops(self, frames, end_effector) -> dict:
        """Pinocchio's own loops for the peers benchmark: ``{(label, quantity): (prepare,
        loop)}``, ``prepare(Q)`` converting once and ``loop(P)`` running
        ``framesForwardKinematics`` (``"fk"``) or ``computeFrameJacobian`` of
        ``end_effector``, ``local_world_aligned`` (``"jacobian"``)."""
        pin, model, data = self.pin, self.model, self.data
        fee, lwa = self.frame_id(end_effector), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

        def fk(P):
            for q in P:
                pin.framesForwardKinematics(model, data, q)

        def jac(P):
            for q in P:
                pin.computeFrameJacobian(model, data, q, fee, lwa)
        return {("pinocchio (fFK loop)", "fk"): (self.native_configurations, fk),
                ("pinocchio (cFJ loop)", "jacobian"): (self.native_configurations, jac)}

    def canonical_q(self, Qp: np.ndarray) -> np.ndarray:
        """Pinocchio's ``(N, model.nq)`` -> canonical ``(N, nq)`` (:meth:`pin_q`'s inverse)."""
        Qp = np.atleast_2d(np.asarray(Qp, dtype=np.float64))
        out = np.zeros((Qp.shape[0], self.nq))
        for name, kind in zip(self.joint_names, self.joint_types):
            j, k = self._joint[name].idx_q, self._q0[name]
            if kind == "continuous":
                out[:, k] = np.arctan2(Qp[:, j + 1], Qp[:, j])
            elif kind == "planar":
                out[:, k:k + 2] = Qp[:, j:j + 2]
                out[:, k + 2] = np.arctan2(Qp[:, j + 3], Qp[:, j + 2])
            else:
                w = q_width(kind)
                out[:, k:k + w] = Qp[:, j:j + w]
        return out

    def dls_ik(self, frames, targets, starts, *, max_iterations: int = 300, pos_tolerance: float = 1e-3,
               rot_tolerance: float = 1e-2, damping: float = 1e-4, dt: float = 1.0, fixed=()):
        """Pinocchio's damped least-squares IK loop (the loop of its documentation,
        "inverse kinematics (clik)"), the frames' rows stacked, per target set and
        start, stopping a target at its first converged start.

        ``targets``: ``(N, K, 4, 4)`` poses (the error of frame ``k`` is
        ``log6(oMf^-1 oMdes)`` in the frame, its rows ``-Jlog6(iMd^-1) J_local``,
        as the documentation) or ``(N, K, 3)`` positions (``p - p_des``, world
        axes, the LOCAL_WORLD_ALIGNED linear rows). Each iteration:
        ``v = -J^T (J J^T + damping I)^-1 e``, ``q <- integrate(q, v dt)``,
        then the 1-DoF joints clamped to the model's limits (the verified
        success counts limits; the documentation's loop has none). Converged:
        every frame's ``|p - p_des| < pos_tolerance`` and rotation angle
        ``< rot_tolerance``, the measure finite-screw's IK uses.
        ``fixed``: joint names whose Jacobian columns are zeroed (``integrate``
        then adds exactly 0 to them). ``starts``: canonical ``(N, R, nq)``. Returns ``(converged (N, R),
        q (N, R, nq) canonical, iterations (N, R))``.
        """
        pin, model, data = self.pin, self.model, self.data
        fids = [self.frame_id(f) for f in frames]
        targets = np.asarray(targets, dtype=np.float64)
        position_only = targets.shape[-1] == 3
        N, R = starts.shape[:2]
        P = self.pin_q(np.asarray(starts, dtype=np.float64).reshape(N * R, self.nq)).reshape(N, R, model.nq)
        clamp = np.array([self._joint[n].idx_q for n, t in zip(self.joint_names, self.joint_types)
                          if t in ("revolute", "prismatic")], dtype=int)
        lo, hi = model.lowerPositionLimit[clamp], model.upperPositionLimit[clamp]
        lwa, local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, pin.ReferenceFrame.LOCAL
        rows = 3 if position_only else 6
        held_v = [self._joint[name].idx_v for name in fixed]
        converged = np.zeros((N, R), bool)
        iterations = np.zeros((N, R), np.int64)
        out = P.copy()
        goals = [[pin.SE3(T[:3, :3], T[:3, 3]) for T in Tn] for Tn in targets] if not position_only else None
        for n in range(N):
            for r in range(R):
                q = P[n, r].copy()
                for it in range(max_iterations + 1):
                    pin.computeJointJacobians(model, data, q)
                    pin.updateFramePlacements(model, data)
                    e = np.empty(rows * len(fids))
                    J = np.empty((rows * len(fids), model.nv))
                    ok = True
                    for k, fid in enumerate(fids):
                        oMf = data.oMf[fid]
                        s = slice(rows * k, rows * (k + 1))
                        if position_only:
                            e[s] = oMf.translation - targets[n, k]
                            J[s] = pin.getFrameJacobian(model, data, fid, lwa)[:3]
                            ok &= np.linalg.norm(e[s]) < pos_tolerance
                        else:
                            iMd = oMf.actInv(goals[n][k])
                            e[s] = pin.log6(iMd).vector
                            J[s] = -pin.Jlog6(iMd.inverse()) @ pin.getFrameJacobian(model, data, fid, local)
                            ok &= (np.linalg.norm(goals[n][k].translation - oMf.translation) < pos_tolerance
                                   and np.linalg.norm(pin.log3(goals[n][k].rotation @ oMf.rotation.T))
                                   < rot_tolerance)
                    if ok or it == max_iterations:
                        converged[n, r] = ok
                        break
                    # J is d(e)/dv for both kinds of rows (the documentation's sign for log6).
                    J[:, held_v] = 0.0
                    v = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(len(e)), e)
                    q = pin.integrate(model, q, v * dt)
                    q[clamp] = np.clip(q[clamp], lo, hi)
                    iterations[n, r] += 1
                out[n, r] = q
                if converged[n, r]:
                    break
        return converged, self.canonical_q(out.reshape(N * R, model.nq)).reshape(N, R, self.nq), iterations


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


# ---------------------------------------------------------------------- second order


class PinocchioSecondOrder:
    """One Pinocchio model of ``robot``'s URDF, answering second-order quantities in
    ``robot``'s layout (docs/second_order.md).

    ``native_mimic=False``: followers are independent Pinocchio joints, fed
    their leader's values when ``robot`` follows them (the chain rule above).
    ``native_mimic=True``: Pinocchio's own mimic model. ``E`` is the ``(pin nv,
    nv)`` map from our velocities to Pinocchio's (``v_pin = E v``); :meth:`q` maps a
    configuration; :meth:`evaluate` answers every quantity of one configuration;
    :meth:`native_loops` are Pinocchio's per-configuration loops for the benchmark.
    """

    def __init__(self, urdf_path, robot, *, floating_base: bool = False, native_mimic: bool = False):
        # The protocol adapter builds the model (joints in Pinocchio's own order; with
        # native_mimic=False the followers are joints of their own, mapped below).
        self.adapter = PinocchioAdapter(urdf_path, mimic=bool(native_mimic), floating_base=floating_base)
        pin, self.model, self.data = self.adapter.pin, self.adapter.model, self.adapter.data
        self.pin = pin
        self.robot = robot
        self.refs = {"world": pin.ReferenceFrame.WORLD, "local": pin.ReferenceFrame.LOCAL,
                     "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}
        own = {j.name: j for j in robot.joints}
        m = self.model
        # (pin joint, our q index, our v index, multiplier, offset, kind)
        self.entries = []
        E = np.zeros((m.nv, robot.nv))
        for i in range(1, m.njoints):
            joint, name = m.joints[i], m.names[i]
            if joint.nq == 0:  # a Pinocchio mimic follower: its leader's column carries it
                continue
            if name in own:
                j, mult, offset = own[name], 1.0, 0.0
            elif name in robot.mimic:
                leader, mult, offset = robot.mimic[name]
                j = own[leader]
            else:
                raise ValueError(f"pinocchio: joint {name!r} is not in the finite-screw model")
            kind = pinocchio_kind(joint, name)
            self.entries.append((joint, j, mult, offset, kind))
            for b in range(joint.nv):
                E[joint.idx_v + b, j.v_index + b] += mult
        self.E = E

    def frame_id(self, frame: str) -> int:
        """Pinocchio's id of body frame ``frame``; ``KeyError`` for an unknown one."""
        return self.adapter.frame_id(frame)

    def q(self, q: np.ndarray) -> np.ndarray:
        """Our ``q (nq,)`` -> Pinocchio's."""
        out = np.zeros(self.model.nq)
        for joint, j, mult, offset, kind in self.entries:
            k, x = joint.idx_q, q[j.q_slice]
            if kind == "continuous":
                t = mult * x[0] + offset
                out[k], out[k + 1] = math.cos(t), math.sin(t)
            elif kind == "planar":
                out[k:k + 2] = x[:2]
                out[k + 2], out[k + 3] = math.cos(x[2]), math.sin(x[2])
            elif kind in ("floating", "ball"):  # [x y z] qx qy qz qw: the same order
                out[k:k + len(x)] = x
            else:  # revolute, prismatic
                out[k] = mult * x[0] + offset
        return out

    def evaluate(self, q, v, a, frames, quantities=SECOND_ORDER_QUANTITIES):
        """Every quantity for one configuration: ``{(quantity, frame, reference): array}``
        in our layout."""
        pin, m, d, E = self.pin, self.model, self.data, self.E
        qp, vp, ap = self.q(q), E @ v, E @ a
        fids = [self.frame_id(f) for f in frames]
        out = {}
        if "jacobian_dot" in quantities:
            pin.computeJointJacobiansTimeVariation(m, d, qp, vp)
            for f, fid in zip(frames, fids):
                for ref, rf in self.refs.items():
                    out["jacobian_dot", f, ref] = pin.getFrameJacobianTimeVariation(m, d, fid, rf) @ E
        if "acceleration" in quantities or "classical_acceleration" in quantities:
            pin.forwardKinematics(m, d, qp, vp, ap)
            pin.updateFramePlacements(m, d)
            for f, fid in zip(frames, fids):
                for ref, rf in self.refs.items():
                    out["acceleration", f, ref] = pin.getFrameAcceleration(m, d, fid, rf).vector.copy()
                    out["classical_acceleration", f, ref] = pin.getFrameClassicalAcceleration(m, d, fid, rf).vector.copy()
        if "hessian" in quantities:
            pin.computeJointJacobians(m, d, qp)
            pin.updateFramePlacements(m, d)
            pin.computeJointKinematicHessians(m, d)  # RuntimeError on a Pinocchio mimic model
            for f, fid in zip(frames, fids):
                for ref, rf in self.refs.items():
                    H = np.asarray(pin.getFrameKinematicHessian(m, d, fid, rf))
                    # Column-major storage seen through C strides (docs/second_order.md).
                    H = H.ravel(order="C").reshape(H.shape, order="F")
                    out["hessian", f, ref] = E.T @ H @ E  # [i, j, k] = sum_ab E[a, j] H[i, a, b] E[b, k]
        return out

    def jacobian_dot_fd(self, q, v, frame, reference, e: float = 1e-6) -> np.ndarray:
        """Pinocchio's own central difference of its frame Jacobian along ``integrate(q, ±e v)``:
        what its J-dot must equal (a check of the peer against itself)."""
        pin, m, d, E = self.pin, self.model, self.data, self.E
        qp, vp = self.q(q), E @ v
        fid, rf = self.frame_id(frame), self.refs[reference]
        J = [pin.computeFrameJacobian(m, d, pin.integrate(m, qp, s * e * vp), fid, rf) @ E for s in (1, -1)]
        return (J[0] - J[1]) / (2 * e)

    def native_loops(self, Qp, Vp, Ap, frame: str) -> dict:
        """Pinocchio's per-configuration loop of each second-order quantity over
        Pinocchio's ``Qp`` (:meth:`q` of each) and ``Vp``, ``Ap`` (``E @ v``), each
        writing into a preallocated array: ``{"jacobian_time_variation",
        "frame_acceleration", "frame_acceleration classical", "kinematic_hessian":
        zero-argument callable}`` (world; the classical one local_world_aligned)."""
        pin, m, d, fid = self.pin, self.model, self.data, self.frame_id(frame)
        B = len(Qp)
        out_jd, out_a, out_h = np.empty((B, 6, m.nv)), np.empty((B, 6)), np.empty((B, 6, m.nv, m.nv))
        WORLD, LWA = pin.ReferenceFrame.WORLD, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

        def jdot():
            for i in range(B):
                pin.computeJointJacobiansTimeVariation(m, d, Qp[i], Vp[i])
                out_jd[i] = pin.getFrameJacobianTimeVariation(m, d, fid, WORLD)

        def acc():
            for i in range(B):
                pin.forwardKinematics(m, d, Qp[i], Vp[i], Ap[i])
                out_a[i] = pin.getFrameAcceleration(m, d, fid, WORLD).vector

        def classical():
            for i in range(B):
                pin.forwardKinematics(m, d, Qp[i], Vp[i], Ap[i])
                out_a[i] = pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector

        def hessian():
            for i in range(B):
                pin.computeJointJacobians(m, d, Qp[i])
                pin.updateFramePlacements(m, d)
                pin.computeJointKinematicHessians(m, d)
                out_h[i] = pin.getFrameKinematicHessian(m, d, fid, WORLD)

        return {"jacobian_time_variation": jdot, "frame_acceleration": acc,
                "frame_acceleration classical": classical, "kinematic_hessian": hessian}


# ---------------------------------------------------------------------- the corpus sweep


def mjcf_agreement(path: Path, mjm, qposes, pose_tol: float = 1e-10) -> dict:
    """Pinocchio's MJCF reader (``buildModelFromMJCF``) against MuJoCo, body poses only.

    ``mjm`` is the file as MuJoCo compiles it (``mujoco_peer.MujocoFile``), ``qposes``
    MuJoCo configurations. Returns ``{"status": "ok" | "load error" | "not installed",
    "pose": worst, "worst_body", "worst_at", "missing_bodies", "missing_joints",
    "convention"}``: where ``q = qpos`` disagrees beyond ``pose_tol``, ``q = qpos - ref``
    and a dropped root placement are tried, and the convention that agrees is named
    (the corpus sweep attributes the defect with it)."""
    try:
        import pinocchio as pin
    except ImportError:
        return {"status": "not installed"}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = pin.buildModelFromMJCF(str(path))
    except Exception as e:  # any failure of the peer is a finding, not our crash
        return {"status": "load error", "reason": short_reason(e)}
    data = model.createData()
    frame_of = {model.frames[i].name: i for i in range(len(model.frames))
                if model.frames[i].type == pin.FrameType.BODY}
    # A peer names unnamed bodies its own way: those are not compared, not "missing".
    missing = [n for i, n in enumerate(mjm.body_names) if i > 0 and n not in frame_of
               and n not in mjm.unnamed_bodies]
    m = mjm.m
    # Pinocchio merges a body's joints into one composite joint "Composite_<first joint>".
    by_body: dict[int, list[int]] = {}
    for j in range(m.njnt):
        by_body.setdefault(int(m.jnt_bodyid[j]), []).append(j)
    blocks = []  # (Pinocchio idx_q, MuJoCo joints in order)
    found = set()
    # Pinocchio names an unnamed free joint "<body>_free".
    pin_name = {f"{mjm.body_names[m.jnt_bodyid[j]]}_free": mjm.joint_names[j] for j in range(m.njnt)
                if m.jnt_type[j] == mjm.FREE and not m.joint(j).name}
    for name in model.names[1:]:
        jm = model.joints[model.getJointId(name)]
        first = name[len("Composite_"):] if name.startswith("Composite_") else name
        first = pin_name.get(first, first)
        if first not in mjm.joint_names:
            continue
        j0 = mjm.joint_names.index(first)
        group = by_body[int(m.jnt_bodyid[j0])] if name.startswith("Composite_") else [j0]
        blocks.append((jm.idx_q, group))
        found.update(group)
    joints_missing = [mjm.joint_names[j] for j in range(m.njnt) if j not in found]

    def to_pinocchio(qp, minus_ref: bool):
        q = pin.neutral(model)
        for start, group in blocks:
            k = start
            for j in group:
                a, t = m.jnt_qposadr[j], m.jnt_type[j]
                if t == mjm.FREE:
                    q[k:k + 7] = np.r_[qp[a:a + 3], qp[a + 4:a + 7], qp[a + 3]]
                    k += 7
                elif t == mjm.BALL:
                    q[k:k + 4] = np.r_[qp[a + 1:a + 4], qp[a]]
                    k += 4
                else:
                    q[k] = qp[a] - (m.qpos0[a] if minus_ref else 0.0)
                    k += 1
        return q

    # The top-level body above each body, for the "root placement lost" test.
    top = [0] * m.nbody
    for i in range(1, m.nbody):
        top[i] = i if m.body_parentid[i] == 0 else top[m.body_parentid[i]]
    jointless = {i for i in range(1, m.nbody) if m.body_parentid[i] == 0 and m.body_jntnum[i] == 0}

    def worst_for(minus_ref: bool, unplaced: bool = False):
        """Worst body error; ``unplaced``: as if every jointless top-level body
        were at the world origin (the placement Pinocchio drops)."""
        worst, worst_at, worst_body = 0.0, None, None
        for c, qp in enumerate(qposes):
            pin.framesForwardKinematics(model, data, to_pinocchio(qp, minus_ref))
            T_mj, _ = mjm.evaluate(qp)
            for i, n in enumerate(mjm.body_names):
                if i == 0 or n not in frame_of:
                    continue
                ref = np.linalg.inv(T_mj[top[i]]) @ T_mj[i] if unplaced and top[i] in jointless else T_mj[i]
                e = float(np.abs(data.oMf[frame_of[n]].homogeneous - ref).max())
                if e > worst:
                    worst, worst_at, worst_body = e, "qpos0" if c == 0 else "random q", n
        return worst, worst_at, worst_body

    worst, worst_at, worst_body = worst_for(False)
    convention = "q = qpos"
    if worst > pose_tol and any(m.qpos0[m.jnt_qposadr[j]] != 0 for j in range(m.njnt)
                                if m.jnt_type[j] in mjm.HINGE_OR_SLIDE):
        alt = worst_for(True)
        if alt[0] < worst:
            worst, worst_at, worst_body = alt
            convention = "q = qpos - ref (MuJoCo's ref is not honoured: its q = 0 is the written pose)"
    if worst > pose_tol and jointless:
        alt = worst_for(convention != "q = qpos", unplaced=True)
        if alt[0] <= pose_tol:
            worst, worst_at, worst_body = alt
            convention += "; root placement lost (a top-level body without a joint loses its pos/quat)"
    return {"status": "ok", "pose": worst, "worst_body": worst_body, "worst_at": worst_at,
            "missing_bodies": missing, "missing_joints": joints_missing, "convention": convention}


class PinocchioURDFPoses:
    """Pinocchio's URDF reader (``buildModelFromUrdf``, mimic off) in the corpus sweep:
    the world pose of every link of a finite-screw robot read from the same file.

    Raises ``ImportError`` (naming the extra) without Pinocchio and whatever
    Pinocchio raises on a file it cannot load.
    """

    def __init__(self, path):
        pin = self.pin = import_peer("pinocchio")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()

    def link_poses(self, robot, q) -> dict[str, np.ndarray]:
        """``{link: T_world_link (4, 4)}`` at our ``q (nq,)`` for each of ``robot``'s frames
        that Pinocchio has as a body frame; 1-DoF joints by name, a continuous
        joint as ``(cos, sin)``."""
        pin, model, data = self.pin, self.model, self.data
        qp = pin.neutral(model)
        for j in robot.joints:
            if model.existJointName(j.name) and j.nq == 1:
                jm = model.joints[model.getJointId(j.name)]
                if jm.nq == 1:
                    qp[jm.idx_q] = q[j.q_index]
                else:  # continuous: cos, sin
                    qp[jm.idx_q:jm.idx_q + 2] = [math.cos(q[j.q_index]), math.sin(q[j.q_index])]
        pin.framesForwardKinematics(model, data, qp)
        return {name: data.oMf[model.getFrameId(name, pin.FrameType.BODY)].homogeneous
                for name in robot.frame_names if model.existFrame(name, pin.FrameType.BODY)}


class PinocchioClosedLoops:
    """Pinocchio's view of a closed-loop MJCF (the closed-loop sweep and its benchmark).

    ``pinocchio.buildModelAndConstraintsFromMJCF`` makes a ``connect`` a
    ``PointAnchorConstraintModel`` (3 rows) and a ``weld`` a
    ``FrameAnchorConstraintModel`` (6 rows), closed at
    ``referenceConfigurations["qpos0"]``. Joints are mapped by name; for the
    joints MJCF makes (hinge, slide, ball, free) Pinocchio's q and v slices are
    laid out as ours. Pinocchio 4.1 reads only the first tree under
    ``<worldbody>`` and refuses a weld to the world: such a file raises
    :class:`~.base.Unsupported` with Pinocchio's message.
    """

    def __init__(self, path, robot):
        self.pin = pin = import_peer("pinocchio")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(path))
        except (ValueError, RuntimeError) as exc:
            raise Unsupported(f"Pinocchio cannot read {Path(path).name}: {short_reason(exc)}") from exc
        self.robot = robot
        self.constraints = list(points) + list(frames)
        self.kinds = ["point"] * len(points) + ["pose"] * len(frames)
        self.data = self.model.createData()
        self.cdatas = [c.createData() for c in self.constraints]
        self.rows = sum(c.residualSize() for c in self.constraints)
        model = self.model
        self.q_index = np.zeros(robot.nq, dtype=int)  # ours -> Pinocchio's
        self.v_index = np.zeros(robot.nv, dtype=int)
        for j in robot.joints:
            if not model.existJointName(j.name):
                raise Unsupported(f"Pinocchio's model of {Path(path).name} has no joint {j.name!r}")
            jid = model.getJointId(j.name)
            if model.nqs[jid] != j.nq or model.nvs[jid] != j.nv:
                raise Unsupported(f"joint {j.name!r}: Pinocchio's widths differ from ours")
            self.q_index[j.q_slice] = np.arange(model.idx_qs[jid], model.idx_qs[jid] + j.nq)
            self.v_index[j.v_slice] = np.arange(model.idx_vs[jid], model.idx_vs[jid] + j.nv)
        if model.nq != robot.nq or model.nv != robot.nv:
            raise Unsupported(f"Pinocchio's model has nq={model.nq}, nv={model.nv}; ours {robot.nq}, {robot.nv}")

    def pin_q(self, q) -> np.ndarray:
        qp = np.zeros(self.model.nq)
        qp[self.q_index] = q
        return qp

    def our_q(self, qp) -> np.ndarray:
        return np.asarray(qp)[self.q_index]

    def reference_configuration(self) -> np.ndarray:
        """Pinocchio's ``qpos0`` in our layout (the loops close there)."""
        return self.our_q(self.model.referenceConfigurations["qpos0"])

    def _residual_jacobian(self, qp, with_jacobian=True):
        pin, model, data = self.pin, self.model, self.data
        if with_jacobian:
            pin.computeJointJacobians(model, data, qp)  # also the forward kinematics
        else:
            pin.forwardKinematics(model, data, qp)
        r, J = [], []
        for c, cd in zip(self.constraints, self.cdatas):
            c.calc(model, data, cd)
            r.append(np.array(cd.constraint_position_error))
            if with_jacobian:
                J.append(c.jacobian(model, data, cd))
        return np.concatenate(r) if r else np.zeros(0), (np.vstack(J) if J else np.zeros((0, model.nv)))

    def residuals(self, q) -> np.ndarray:
        """Every constraint's ``constraint_position_error``, stacked, at our ``q (nq,)``."""
        return self._residual_jacobian(self.pin_q(q), with_jacobian=False)[0]

    def jacobian(self, q) -> np.ndarray:
        """The constraints' Jacobians, stacked, ``(rows, nv)`` in our velocity columns."""
        _, J = self._residual_jacobian(self.pin_q(q))
        return J[:, self.v_index]

    def newton(self, Q, hold=(), *, tol: float = 1e-12, max_iterations: int = 100, damping: float = 1e-12):
        """A Newton loop per configuration on Pinocchio's constraint models, as its
        closed-chain examples write it: residual and Jacobian, the damped minimum-norm
        step ``dv = -J^T (J J^T + mu I)^-1 r`` on the columns not held, then
        ``pinocchio.integrate``; stops when every row is within ``tol``. ``Q (B, nq)``
        in our layout; returns ``(Q_out (B, nq), converged (B,), iterations (B,))``."""
        pin, model = self.pin, self.model
        held = np.zeros(model.nv, dtype=bool)
        for j in self.robot.joints:
            if j.name in tuple(hold):
                held[self.v_index[j.v_slice]] = True
        free = np.flatnonzero(~held)
        Q = np.atleast_2d(np.asarray(Q, dtype=np.float64))
        out = np.empty_like(Q)
        converged = np.zeros(len(Q), dtype=bool)
        iterations = np.zeros(len(Q), dtype=int)
        dv = np.zeros(model.nv)
        for b, q in enumerate(Q):
            qp = self.pin_q(q)
            for it in range(max_iterations + 1):
                r, J = self._residual_jacobian(qp)
                if np.abs(r).max(initial=0.0) <= tol:
                    converged[b] = True
                    break
                if it == max_iterations:
                    break
                Jf = J[:, free]
                G = Jf @ Jf.T
                G[np.diag_indices_from(G)] += damping * max(G.diagonal().max(), 1e-300)
                dv[:] = 0.0
                dv[free] = -Jf.T @ np.linalg.solve(G, r)
                qp = pin.integrate(model, qp, dv)
            out[b] = self.our_q(qp)
            iterations[b] = it
        return out, converged, iterations
