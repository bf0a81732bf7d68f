"""MuJoCo (``mujoco``): its URDF importer, prepared for kinematics, or an MJCF as it is.

What MuJoCo does differently and how this adapter reconciles it
(docs/peers.md):

- URDF import fuses fixed-joint links into their parents unless
  ``<mujoco><compiler fusestatic="false"/></mujoco>`` is in the file, and it
  loads meshes and validates inertias that kinematics does not need: the
  adapter feeds it :func:`~.base.urdf_kinematics_xml` (geometry stripped,
  placeholder inertias, that compiler block). Every link is then a body of the
  same name; a root link merged into the world is the world body.
- ``mj_kinematics`` then ``mj_comPos`` before ``mj_jacBody``; ``mj_jacBody``
  is the world-axes Jacobian of the body origin, Pinocchio's
  ``local_world_aligned`` (the other two references follow from the pose).
- Free joint: ``qpos = [x y z qw qx qy qz]`` is the body's pose in the world
  and its linear velocity is in world axes (angular in the body's). A ball
  joint's ``qpos`` is ``[qw qx qy qz]``, velocity in the body's axes.
- A URDF planar joint becomes three joints ``NAME_TX``, ``NAME_TY``,
  ``NAME_RZ``, the slides along the plane's fixed axes (the canonical
  ``vx vy`` are in the child's axes: rotated by ``theta`` here); a continuous
  joint one unlimited hinge.
- Mimic joints become equality constraints, which do not move kinematics:
  followers are independent, so in ``followed`` mode a robot with mimic joints
  is skipped.
- ``mj_jacBody`` crashes the process on a model with ``nv = 0``
  (hector_quadrotor, iris_simple): such a model has an empty Jacobian, built
  here without calling MuJoCo.
"""

from __future__ import annotations

import numpy as np

from .base import (REFERENCES, Adapter, FromLocalWorldAligned, Unsupported, file_format,
                   import_peer, matrix_to_quat_wxyz, quat_xyzw_to_matrix,
                   urdf_joint_origins, urdf_kinematics_xml, urdf_mimic_joints)

__all__ = ["MujocoAdapter"]


class MujocoAdapter(FromLocalWorldAligned, Adapter):
    name = "mujoco"
    tolerance_class = "float64"
    formats = ("urdf", "mjcf")
    follows_mimic = False
    references = REFERENCES

    def __init__(self, path, *, mimic: bool, joint_names=None):
        mujoco = self._mj = import_peer("mujoco")
        fmt = file_format(path)
        self._origin = {}
        if fmt == "urdf":
            followers = urdf_mimic_joints(path)
            if mimic and followers:
                raise Unsupported(f"mujoco cannot follow mimic joints (its equality constraint does "
                                  f"not move kinematics; {len(followers)} followers in this URDF)")
            self.model = mujoco.MjModel.from_xml_string(urdf_kinematics_xml(path, mujoco=True))
            self._origin = urdf_joint_origins(path)
        elif fmt == "mjcf":
            # MuJoCo's own format, as it is; only a moving body without mass (a
            # kinematics-only file) gets the placeholder inertia MuJoCo insists on.
            spec = mujoco.MjSpec.from_file(str(path))
            for body in spec.bodies:
                if body.name != "world" and body.mass == 0:
                    body.mass, body.inertia, body.explicitinertial = 1.0, [1e-3] * 3, True
            self.model = spec.compile()
        else:
            raise Unsupported(f"mujoco reads URDF and MJCF, not {fmt}")
        m = self.model
        self.data = mujoco.MjData(m)
        J = mujoco.mjtJoint
        by_name = {m.joint(i).name: i for i in range(m.njnt)}
        # canonical name -> list of (mujoco joint id, role)
        self._parts, native = {}, {}
        used = set()
        for name, i in by_name.items():
            if i in used:
                continue
            t = m.jnt_type[i]
            if name.endswith("_TX") and fmt == "urdf":
                base = name[:-3]
                ids = [by_name.get(base + s) for s in ("_TX", "_TY", "_RZ")]
                if None not in ids:
                    native[base], self._parts[base] = "planar", ids
                    used.update(ids)
                    continue
            if t == J.mjJNT_FREE:
                native[name] = "floating"
            elif t == J.mjJNT_BALL:
                native[name] = "ball"
            elif t == J.mjJNT_SLIDE:
                native[name] = "prismatic"
            else:
                native[name] = "revolute" if m.jnt_limited[i] else "continuous"
            self._parts[name] = [i]
            used.add(i)
        # revolute vs continuous (limits or none) only guides sampling; the harness samples
        # from finite-screw's model.
        self._adopt_order(native, joint_names)
        self.frame_names = [m.body(b).name for b in range(m.nbody) if m.body(b).name]
        if fmt == "urdf":
            # The root link: a body of its own (fusestatic="false") or merged into the world.
            import xml.etree.ElementTree as ET

            root = ET.parse(str(path)).getroot()
            children = {j.find("child").get("link") for j in root.findall("joint")
                        if j.find("child") is not None}
            roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
            self._world_alias = [r for r in roots if r not in self.frame_names]
            self.frame_names += self._world_alias
        else:
            self._world_alias = []
        self.lower = np.full(self.nq, -np.inf)
        self.upper = np.full(self.nq, np.inf)
        for n, kind in zip(self.joint_names, self.joint_types):
            i = self._parts[n][0]
            if kind in ("revolute", "prismatic") and m.jnt_limited[i]:
                self.lower[self._q0[n]], self.upper[self._q0[n]] = m.jnt_range[i]

    def _body(self, frame: str) -> int:
        if frame in self._world_alias:
            return 0
        b = self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_BODY, frame)
        if b < 0:
            raise KeyError(f"mujoco: unknown body {frame!r}")
        return b

    def mj_q(self, q: np.ndarray) -> np.ndarray:
        """One canonical configuration -> MuJoCo's ``qpos``."""
        m = self.model
        qpos = m.qpos0.copy()
        for n, kind in zip(self.joint_names, self.joint_types):
            k, parts = self._q0[n], self._parts[n]
            adr = [int(m.jnt_qposadr[i]) for i in parts]
            if kind == "floating":
                # qpos is the body's pose in the world: the joint's origin times the motion.
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = quat_xyzw_to_matrix(q[k + 3:k + 7]), q[k:k + 3]
                T = self._origin.get(n, np.eye(4)) @ T
                qpos[adr[0]:adr[0] + 3] = T[:3, 3]
                qpos[adr[0] + 3:adr[0] + 7] = matrix_to_quat_wxyz(T[:3, :3])
            elif kind == "ball":
                qpos[adr[0]] = q[k + 3]
                qpos[adr[0] + 1:adr[0] + 4] = q[k:k + 3]
            elif kind == "planar":
                for a, x in zip(adr, q[k:k + 3]):
                    qpos[a] = x
            else:
                qpos[adr[0]] = q[k]
        return qpos

    def _forward(self, q):
        self.data.qpos[:] = self.mj_q(q)
        self._mj.mj_kinematics(self.model, self.data)

    def _pose(self, b: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[b].reshape(3, 3)
        T[:3, 3] = self.data.xpos[b]
        return T

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        bodies = [self._body(f) for f in frames]
        out = np.empty((Q.shape[0], len(bodies), 4, 4))
        for n, q in enumerate(Q):
            self._forward(q)
            for k, b in enumerate(bodies):
                out[n, k] = self._pose(b)
        return out

    def _columns(self):
        """Canonical v column -> MuJoCo dof, and the free / planar blocks to re-express."""
        m, cols, free, planar = self.model, [], [], []
        for n, kind in zip(self.joint_names, self.joint_types):
            parts = self._parts[n]
            adr = [int(m.jnt_dofadr[i]) for i in parts]
            if kind == "floating":
                free.append((len(cols), parts[0]))
                cols += list(range(adr[0], adr[0] + 6))
            elif kind == "ball":
                cols += list(range(adr[0], adr[0] + 3))
            else:
                if kind == "planar":
                    planar.append((len(cols), self._q0[n] + 2))
                cols += adr
        return np.array(cols, dtype=int), free, planar

    def _jacobian_lwa(self, Q, frame):
        """``(N, 6, nv)`` world-axes Jacobians of the body origin, and ``(N, 4, 4)`` poses."""
        mj, m, d = self._mj, self.model, self.data
        b = self._body(frame)
        out, poses = np.zeros((Q.shape[0], 6, self.nv)), np.empty((Q.shape[0], 4, 4))
        cols, free, planar = self._columns()
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for n, q in enumerate(Q):
            self._forward(q)
            poses[n] = self._pose(b)
            if m.nv == 0 or b == 0:
                continue  # nothing moves it; and mj_jacBody crashes on nv = 0
            mj.mj_comPos(m, d)
            mj.mj_jacBody(m, d, jacp, jacr, b)
            J = np.concatenate([jacp, jacr])[:, cols]
            for c, i in free:
                # Free-joint linear velocity is in world axes, the canonical one in the
                # body's: J_canonical = J_mj @ R_body on those columns.
                R = d.xmat[m.jnt_bodyid[i]].reshape(3, 3)
                J[:, c:c + 3] = J[:, c:c + 3] @ R
            for c, k in planar:
                # _TX / _TY slide along the plane's fixed axes; the canonical (vx, vy)
                # are in the child's axes, turned by theta: J_canonical = J_mj @ R(theta).
                ct, st = np.cos(q[k]), np.sin(q[k])
                J[:, c:c + 2] = J[:, c:c + 2] @ np.array([[ct, -st], [st, ct]])
            out[n] = J
        return out, poses
