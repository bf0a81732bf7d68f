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
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np

from .base import (REFERENCES, Adapter, FromLocalWorldAligned, Unsupported, file_format,
                   import_peer, matrix_to_quat_wxyz, quat_xyzw_to_matrix, urdf_joint_origins,
                   urdf_kinematics_xml, urdf_mimic_joints)

__all__ = ["DrakeAdapter"]

_KIND = {"revolute": "revolute", "prismatic": "prismatic", "quaternion_floating": "floating",
         "planar": "planar", "ball_rpy": None}


class DrakeAdapter(FromLocalWorldAligned, Adapter):
    name = "drake"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = False
    references = REFERENCES

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        plant_mod = import_peer("pydrake.multibody.plant")
        parsing = import_peer("pydrake.multibody.parsing")
        self._tree = import_peer("pydrake.multibody.tree")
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
            joint = plant.get_joint(self._tree.JointIndex(k))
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
        self._bodies = {}
        for k in range(plant.num_bodies()):
            body = plant.get_body(self._tree.BodyIndex(k))
            self._bodies[body.name()] = body  # the world too: a URDF link named "world" is it
        self.frame_names = list(self._bodies)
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
        return self.plant.EvalBodyPoseInWorld(self.context, self._bodies[frame]).GetAsMatrix4()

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
        plant, tree = self.plant, self._tree
        body_frame = self._bodies[frame].body_frame()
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
