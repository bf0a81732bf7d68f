"""Drake (pip ``drake``): a ``MultibodyPlant`` parsed from the URDF (docs/peers.md).

- The root link is welded to the world; otherwise Drake gives it a free
  floating joint of its own.
- ``CalcJacobianSpatialVelocity`` with the world as measured-in and
  expressed-in frame and the body origin as the point is Pinocchio's
  ``local_world_aligned``, with the **angular rows first**: the adapter swaps
  them into ``(v; w)``.
- Joints are mapped by name. Drake ignores a URDF floating joint and floats
  its child with a ``QuaternionFloatingJoint`` named after the child body:
  ``q = [qw qx qy qz x y z]`` is the child's pose in the world (the URDF
  joint's origin is folded in here), ``v = [w v]`` in world axes,
  re-expressed here in the child's axes (the canonical convention). A planar joint's translational velocity is in its
  parent-side frame ``F``, rotated here into the child's.
- Mimic joints: Drake's continuous plant does not drive followers, so in
  ``followed`` mode a robot with mimic joints is skipped; in ``independent``
  mode the ``<mimic>`` tags are removed before parsing (Drake rejects some
  that the other systems ignore, e.g. talos' mimic on a fixed joint).
- Geometry is stripped before parsing (:func:`~.base.urdf_kinematics_xml`):
  Drake resolves ``package://`` meshes that kinematics does not need.

Beyond the protocol, this module holds every other call into Drake that the
validation makes: :meth:`DrakeAdapter.native_loops` (the library's own loops,
for the peers benchmark), :class:`DrakeBiasAcceleration` (the second-order
sweep) and :func:`drake_link_poses` (an SDF file's link poses, the corpus
sweep's and the SDF tests' reference).
"""

from __future__ import annotations

import logging
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .base import (REFERENCES, Adapter, FromLocalWorldAligned, Unsupported, file_format,
                   import_peer, matrix_to_quat_wxyz, quat_xyzw_to_matrix, urdf_joint_origins,
                   urdf_kinematics_xml, urdf_mimic_joints)

__all__ = ["DrakeAdapter", "DrakeBiasAcceleration", "DrakeClosedLoops", "bundled_sdf_files", "drake_link_poses", "installed"]

_KIND = {"revolute": "revolute", "prismatic": "prismatic", "quaternion_floating": "floating",
         "planar": "planar", "ball_rpy": None}


class DrakeAdapter(FromLocalWorldAligned, Adapter):
    """Drake's ``MultibodyPlant`` of the URDF. Beyond the protocol: ``plant`` and
    ``context``; ``tree`` (the ``pydrake.multibody.tree`` module); ``bodies``
    (body name -> Drake body, the world's too); :meth:`drake_q`."""

    name = "drake"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = False
    references = REFERENCES

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        plant_mod = import_peer("pydrake.multibody.plant")
        parsing = import_peer("pydrake.multibody.parsing")
        self.tree = import_peer("pydrake.multibody.tree")
        # Drake reports every URDF tag it ignores (safety_controller, gazebo, ...)
        # through Python logging; they say nothing about kinematics.
        logging.getLogger("drake").setLevel(logging.ERROR)
        if file_format(urdf_path) != "urdf":
            raise Unsupported("the drake adapter reads URDF only")
        followers = urdf_mimic_joints(urdf_path)
        if mimic and followers:
            raise Unsupported(f"drake's continuous plant does not drive mimic followers "
                              f"({len(followers)} in this URDF)")
        xml = urdf_kinematics_xml(urdf_path, strip_mimic=True)
        urdf = ET.fromstring(xml)
        children = {j.find("child").get("link") for j in urdf.findall("joint")
                    if j.find("child") is not None}
        roots = [link.get("name") for link in urdf.findall("link") if link.get("name") not in children]
        types = {j.get("name"): j.get("type") for j in urdf.findall("joint")}

        plant = self.plant = plant_mod.MultibodyPlant(0.0)
        parsing.Parser(plant).AddModelsFromString(xml, "urdf")
        if len(roots) == 1 and roots[0] != "world":
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(roots[0]))
        plant.Finalize()
        self.context = plant.CreateDefaultContext()
        # Drake ignores a URDF floating joint and floats its child with a joint of
        # the child's name: map it back to the URDF joint, whose origin is then in q.
        floating = {j.find("child").get("link"): j.get("name") for j in urdf.findall("joint")
                    if j.get("type") == "floating" and j.find("child") is not None}
        self._origin = {}
        origins = urdf_joint_origins(urdf_path)
        self._joints, native = {}, {}
        for k in range(plant.num_joints()):
            joint = plant.get_joint(self.tree.JointIndex(k))
            if joint.num_velocities() == 0:
                continue  # welds (fixed joints, and the root's)
            kind = _KIND.get(joint.type_name())
            if kind is None:
                raise Unsupported(f"drake joint {joint.name()!r} of type {joint.type_name()}")
            if kind == "revolute" and types.get(joint.name()) == "continuous":
                kind = "continuous"
            name = joint.name()
            if kind == "floating" and name not in types and joint.child_body().name() in floating:
                name = floating[joint.child_body().name()]
                self._origin[name] = origins.get(name, np.eye(4))
            native[name] = kind
            self._joints[name] = joint
        self._adopt_order(native, joint_names)
        self.bodies = {}
        for k in range(plant.num_bodies()):
            body = plant.get_body(self.tree.BodyIndex(k))
            self.bodies[body.name()] = body  # the world too: a URDF link named "world" is it
        self.frame_names = list(self.bodies)
        self._world = plant.world_frame()
        self.lower = np.full(self.nq, -np.inf)
        self.upper = np.full(self.nq, np.inf)
        lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        for n, kind in zip(self.joint_names, self.joint_types):
            if kind in ("revolute", "prismatic"):
                s = self._joints[n].position_start()
                self.lower[self._q0[n]], self.upper[self._q0[n]] = lo[s], hi[s]

    def drake_q(self, q: np.ndarray) -> np.ndarray:
        """One canonical configuration -> the plant's positions."""
        out = np.asarray(self.plant.GetDefaultPositions(), dtype=float).copy()
        for n, kind in zip(self.joint_names, self.joint_types):
            s, k = self._joints[n].position_start(), self._q0[n]
            if kind == "floating":  # canonical x y z qx qy qz qw -> qw qx qy qz x y z
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = quat_xyzw_to_matrix(q[k + 3:k + 7]), q[k:k + 3]
                T = self._origin.get(n, np.eye(4)) @ T
                out[s:s + 4] = matrix_to_quat_wxyz(T[:3, :3])
                out[s + 4:s + 7] = T[:3, 3]
            elif kind == "planar":
                out[s:s + 3] = q[k:k + 3]
            else:
                out[s] = q[k]
        return out

    def _set(self, q):
        self.plant.SetPositions(self.context, self.drake_q(q))

    def _pose(self, frame):
        return self.plant.EvalBodyPoseInWorld(self.context, self.bodies[frame]).GetAsMatrix4()

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        out = np.empty((Q.shape[0], len(frames), 4, 4))
        for n, q in enumerate(Q):
            self._set(q)
            for k, f in enumerate(frames):
                out[n, k] = self._pose(f)
        return out

    def _jacobian_lwa(self, Q, frame):
        """``(N, 6, nv)`` world-axes Jacobians of the body origin, and ``(N, 4, 4)`` poses."""
        plant, tree = self.plant, self.tree
        body_frame = self.bodies[frame].body_frame()
        out, poses = np.empty((Q.shape[0], 6, self.nv)), np.empty((Q.shape[0], 4, 4))
        for n, q in enumerate(Q):
            self._set(q)
            Jd = plant.CalcJacobianSpatialVelocity(
                self.context, tree.JacobianWrtVariable.kV, body_frame, np.zeros(3),
                self._world, self._world)
            Jd = np.concatenate([Jd[3:], Jd[:3]])  # (w; v) -> (v; w)
            J = np.empty((6, self.nv))
            for name, kind in zip(self.joint_names, self.joint_types):
                joint, c = self._joints[name], self._v0[name]
                s = joint.velocity_start()
                if kind == "floating":
                    # Drake v = [w_FM; v_FM] in F; canonical (v; w) in M's axes.
                    R = self._rotation_FM(joint)
                    J[:, c:c + 3] = Jd[:, s + 3:s + 6] @ R
                    J[:, c + 3:c + 6] = Jd[:, s:s + 3] @ R
                elif kind == "planar":
                    # Drake v = [vx vy wz], translation in F; canonical in M's axes.
                    th = q[self._q0[name] + 2]
                    R2 = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
                    J[:, c:c + 2] = Jd[:, s:s + 2] @ R2
                    J[:, c + 2] = Jd[:, s + 2]
                else:
                    J[:, c] = Jd[:, s]
            out[n], poses[n] = J, self._pose(frame)
        return out, poses

    def _rotation_FM(self, joint) -> np.ndarray:
        X_FM = joint.frame_on_parent().CalcPose(self.context, joint.frame_on_child())
        return X_FM.inverse().rotation().matrix()

    def native_loops(self, frames, end_effector) -> dict:
        """Drake's own loops, without this adapter's conversions (the peers benchmark):
        ``{(label, quantity): (prepare, loop)}``; ``prepare(Q)`` converts canonical
        configurations once, ``loop(P)`` runs ``SetPositions`` and
        ``EvalBodyPoseInWorld`` of ``frames`` (``"fk"``) or
        ``CalcJacobianSpatialVelocity`` of ``end_effector`` (``"jacobian"``)."""
        plant, ctx, kV = self.plant, self.context, self.tree.JacobianWrtVariable.kV
        bodies = [self.bodies[f] for f in frames]
        bf, world = self.bodies[end_effector].body_frame(), plant.world_frame()

        def prepare(Q):
            return [self.drake_q(q) for q in Q]

        def fk(P):
            for q in P:
                plant.SetPositions(ctx, q)
                for body in bodies:
                    plant.EvalBodyPoseInWorld(ctx, body)

        def jac(P):
            for q in P:
                plant.SetPositions(ctx, q)
                plant.CalcJacobianSpatialVelocity(ctx, kV, bf, np.zeros(3), world, world)
        return {("drake (SetPositions + poses loop)", "fk"): (prepare, fk),
                ("drake (CalcJacobianSpatialVelocity loop)", "jacobian"): (prepare, jac)}


class DrakeBiasAcceleration:
    """Drake's bias acceleration ``J-dot v`` of a frame origin (``CalcBiasSpatialAcceleration``,
    measured and expressed in the world): our ``local_world_aligned`` ``J-dot @ v``.

    Built on :class:`DrakeAdapter` (its URDF preparation, welded root,
    ``drake_q``); 1-DoF robots, followers independent, velocities mapped by
    joint name (``velocity_start``).
    """

    def __init__(self, urdf_path, robot):
        if any(t not in ("revolute", "continuous", "prismatic") for t in robot.joint_types) or robot.mimic:
            raise ValueError("drake bias peer: 1-DoF joints only, followers independent")
        self.adapter = DrakeAdapter(urdf_path, mimic=False, joint_names=list(robot.joint_names))
        plant = self.adapter.plant
        self.vstart = np.array([plant.GetJointByName(j.name).velocity_start() for j in robot.joints], dtype=int)
        self.kV = self.adapter.tree.JacobianWrtVariable.kV

    def bias(self, q, v, frame) -> np.ndarray:
        """``(6,)`` rows (linear; angular)."""
        plant, ctx = self.adapter.plant, self.adapter.context
        plant.SetPositions(ctx, self.adapter.drake_q(q))
        vd = np.zeros(plant.num_velocities())
        vd[self.vstart] = v
        plant.SetVelocities(ctx, vd)
        A = plant.CalcBiasSpatialAcceleration(ctx, self.kV, plant.GetBodyByName(frame).body_frame(), np.zeros(3),
                                              plant.world_frame(), plant.world_frame())
        return np.concatenate([A.translational(), A.rotational()])


# ---------------------------------------------------------------------- SDF files


def installed() -> bool:
    """Whether pydrake can be imported (found without importing it)."""
    import importlib.util

    return importlib.util.find_spec("pydrake") is not None


def bundled_sdf_files() -> list[Path]:
    """The SDF files the drake wheel ships (under ``pydrake/share``), sorted; none
    without drake. Found without importing pydrake."""
    import importlib.util

    spec = importlib.util.find_spec("pydrake")
    if spec is None or not spec.submodule_search_locations:
        return []
    return sorted((Path(list(spec.submodule_search_locations)[0]) / "share").rglob("*.sdf"))


def drake_link_poses(source: str | Path, robot, q: np.ndarray, model: str | None = None) -> dict[str, np.ndarray]:
    """Drake's world pose of every link of ``robot`` (our SDF reading) at our ``q``.

    Joints by name: a ball joint is Drake's BallRpyJoint (our quaternion as
    roll-pitch-yaw), a universal joint ``j`` with our ``j`` and ``j::axis2``
    is Drake's two angles. Links no joint moves are Drake's free bodies at
    their default (file) pose. Nested-model links ``inner::a`` are Drake's
    body ``a`` of model instance ``<model>::inner``.
    """
    Quaternion = import_peer("pydrake.common.eigen_geometry").Quaternion
    drake_math = import_peer("pydrake.math")
    RollPitchYaw, RotationMatrix = drake_math.RollPitchYaw, drake_math.RotationMatrix
    Parser = import_peer("pydrake.multibody.parsing").Parser
    MultibodyPlant = import_peer("pydrake.multibody.plant").MultibodyPlant

    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    if isinstance(source, Path):
        instances = parser.AddModels(str(source))
    else:
        instances = parser.AddModelsFromString(source, "sdf")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    by_name = {plant.GetModelInstanceName(i): i for i in instances}
    top = model if model is not None else robot.name
    universal: dict[str, list] = {}

    def instance_of(scoped: str):
        parts = scoped.split("::")
        inst = by_name.get("::".join([top] + parts[:-1]))
        if inst is None and len(parts) > 1:  # a partially flattened name (M1::L1): a body of the model itself
            return by_name.get(top, instances[0]), scoped
        return (instances[0] if inst is None else inst), parts[-1]

    for j in robot.joints:
        base = j.name.split("::axis2")[0]
        inst, short = instance_of(base)
        try:
            J = plant.GetJointByName(short, inst)
        except RuntimeError:  # Drake files a joint under its child's model instance
            J = plant.GetJointByName(short)
        if j.type == "ball":
            x, y, z, w = q[j.q_slice] / np.linalg.norm(q[j.q_slice])
            J.set_angles(ctx, RollPitchYaw(RotationMatrix(Quaternion(w, x, y, z))).vector())
        elif J.num_positions() == 2:
            universal.setdefault(base, [J, [0.0, 0.0]])[1][1 if j.name.endswith("::axis2") else 0] = q[j.q_index]
        elif j.type == "prismatic":
            J.set_translation(ctx, q[j.q_index])
        elif j.type == "screw":  # its coordinate is the angle (the binding has no set_rotation)
            positions = plant.GetPositions(ctx)
            positions[J.position_start()] = q[j.q_index]
            plant.SetPositions(ctx, positions)
        else:
            J.set_angle(ctx, q[j.q_index])
    for J, angles in universal.values():
        J.set_angles(ctx, angles)
    out = {}
    for n in robot.frame_names:
        if n == "world":
            continue
        inst, short = instance_of(n)
        out[n] = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(short, inst)).GetAsMatrix4()
    return out


class DrakeClosedLoops:
    """Drake's view of a closed-loop MJCF (the closed-loop sweep and its benchmark).

    Drake's MuJoCo parser turns each ``connect`` into a ball constraint of the
    plant (Drake 1.51 ignores ``<weld>`` equalities, with a warning); a loop is
    solved through ``InverseKinematics`` with ``AddMultibodyPlantConstraints``.
    :meth:`assemble` fixes the held joints by equal bounds and solves from a
    start (the plant's constraints only, no cost), with the feasibility
    tolerance set to ``tol`` for SNOPT. Joints map by name: Drake makes an
    MJCF ball a ``BallRpyJoint`` (roll-pitch-yaw q) and a free joint a
    ``QuaternionFloatingJoint`` (``[qw qx qy qz x y z]``).
    """

    def __init__(self, path, robot):
        import_peer("pydrake")
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        self.robot = robot
        self.plant = plant = MultibodyPlant(0.0)
        logging.getLogger("drake").setLevel(logging.ERROR)
        try:
            Parser(plant).AddModels(str(path))
            plant.Finalize()
        except RuntimeError as exc:
            raise Unsupported(f"Drake cannot read {Path(path).name}: {exc}") from exc
        self.starts = {}
        for j in robot.joints:
            try:
                dj = plant.GetJointByName(j.name)
            except RuntimeError as exc:
                raise Unsupported(f"Drake's plant has no joint {j.name!r}") from exc
            self.starts[j.name] = (dj.position_start(), dj.num_positions())
        self.ball_constraints = plant.num_constraints()

    def drake_q(self, q) -> np.ndarray:
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.math import RollPitchYaw, RotationMatrix

        qd = np.zeros(self.plant.num_positions())
        for j in self.robot.joints:
            s, n = self.starts[j.name]
            x = q[j.q_slice]
            if j.type == "floating":
                xd = [x[6], x[3], x[4], x[5], x[0], x[1], x[2]]
            elif j.type == "ball":
                w = np.array([x[3], x[0], x[1], x[2]]) / np.linalg.norm(x)
                xd = RollPitchYaw(RotationMatrix(Quaternion(w))).vector()
            else:
                xd = x
            qd[s:s + n] = xd
        return qd

    def our_q(self, qd) -> np.ndarray:
        from pydrake.math import RollPitchYaw, RotationMatrix

        q = np.zeros(self.robot.nq)
        for j in self.robot.joints:
            s, n = self.starts[j.name]
            x = qd[s:s + n]
            if j.type == "floating":
                quat = np.array([x[1], x[2], x[3], x[0]])
                q[j.q_slice] = np.concatenate([x[4:7], quat / np.linalg.norm(quat)])
            elif j.type == "ball":
                w = RotationMatrix(RollPitchYaw(x)).ToQuaternion().wxyz()
                q[j.q_slice] = [w[1], w[2], w[3], w[0]]
            else:
                q[j.q_slice] = x
        return q

    def _program(self, hold, start_d, tol):
        from pydrake.multibody.inverse_kinematics import AddMultibodyPlantConstraints, InverseKinematics

        ik = InverseKinematics(self.plant)
        prog = ik.get_mutable_prog()
        bindings = AddMultibodyPlantConstraints(self.plant, ik.q(), prog, ik.context())
        for name in hold:
            s, n = self.starts[name]
            prog.AddBoundingBoxConstraint(start_d[s:s + n], start_d[s:s + n], ik.q()[s:s + n])
        return ik, prog, bindings

    def violation(self, q) -> float:
        """The largest violation of the constraints AddMultibodyPlantConstraints adds, at our q."""
        ik, prog, bindings = self._program((), self.drake_q(q), 0.0)
        qd = self.drake_q(q)
        worst = 0.0
        for b in bindings:
            value = prog.EvalBinding(b, qd)
            ev = b.evaluator()
            v = np.maximum(ev.lower_bound() - value, 0) + np.maximum(value - ev.upper_bound(), 0)
            worst = max(worst, float(np.abs(v).max(initial=0.0)))
        return worst

    def assemble(self, start, hold=(), *, tol: float = 1e-12):
        """Solve the plant's constraints from our ``start (nq,)`` with the ``hold`` joints
        fixed at their values there. Returns ``(q (nq,) ours, success, violation)``,
        ``violation`` the largest of the plant's constraints at the solution."""
        from pydrake.solvers import SnoptSolver, Solve, SolverOptions

        start_d = self.drake_q(start)
        ik, prog, bindings = self._program(tuple(hold), start_d, tol)
        options = SolverOptions()
        options.SetOption(SnoptSolver.id(), "Major feasibility tolerance", tol)
        options.SetOption(SnoptSolver.id(), "Major optimality tolerance", tol)
        result = Solve(prog, start_d, options)
        qd = result.GetSolution(ik.q())
        worst = 0.0
        for b in bindings:
            value = prog.EvalBinding(b, qd)
            ev = b.evaluator()
            v = np.maximum(ev.lower_bound() - value, 0) + np.maximum(value - ev.upper_bound(), 0)
            worst = max(worst, float(np.abs(v).max(initial=0.0)))
        return self.our_q(qd), bool(result.is_success()), worst

    def body_poses(self, q, bodies) -> np.ndarray:
        """``T_world_body (len(bodies), 4, 4)`` at our ``q``, Drake's plant forward kinematics."""
        plant = self.plant
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, self.drake_q(q))
        return np.array([plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(b)).GetAsMatrix4() for b in bodies])


# ---------------------------------------------------------------------- SDF loops (Cassie)
# Drake 1.51 refuses SDF loops ("Drake currently does not support automatic
# modeling" of loops), so the closed-loop sweep (validation/closed_loops.py,
# Cassie's rows) reads the file with the joints that finite-screw records as
# closures (loop joints, ``gearbox`` joints: ``robot.closures``) removed, sets
# Drake's joints from our ``q`` by name, and compares the link poses; the loops'
# gaps are then measured on Drake's poses (docs/sdf.md, "Loops").


def drake_tree_without_loops(path: Path, robot):
    """Drake's plant of an SDF with its loop and gearbox joints removed (Drake 1.51 refuses
    SDF loops) and its visuals, collisions and plugins dropped (no meshes needed)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    text = Path(path).read_text()
    loops = {c.name for c in robot.closures}
    for tag in ("visual", "collision", "plugin"):
        text = re.sub(rf"<{tag}\b.*?</{tag}>", "", text, flags=re.S)
    text = re.sub(r'<joint name="([^"]+)".*?</joint>', lambda m: "" if m.group(1) in loops else m.group(0),
                  text, flags=re.S)
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "sdf")
    plant.Finalize()
    return plant


def drake_tree_link_poses(plant, robot, q, links) -> np.ndarray:
    """``(len(links), 4, 4)``: Drake's link poses with its joints set from our ``q`` (a ball
    joint's quaternion as Drake's roll-pitch-yaw; a parentless link at our pose)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    ctx = plant.CreateDefaultContext()
    for j in robot.joints:
        dj = plant.GetJointByName(j.name)
        if j.type == "ball":
            x, y, z, w = q[j.q_index:j.q_index + 4]
            dj.set_angles(ctx, RollPitchYaw(RotationMatrix(Quaternion(w, x, y, z))).vector())
        elif j.type == "prismatic":
            dj.set_translation(ctx, q[j.q_index])
        else:
            dj.set_angle(ctx, q[j.q_index])
    T_ours = robot.forward_kinematics(q, links)
    for name, T in zip(links, T_ours):
        body = plant.GetBodyByName(name)
        if (body.is_floating_base_body() if hasattr(body, "is_floating_base_body") else body.is_floating()):
            plant.SetFreeBodyPose(ctx, body, RigidTransform(T))
    return np.array([plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(n)).GetAsMatrix4() for n in links])
