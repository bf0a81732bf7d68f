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

Beyond the protocol, this module holds every other call into MuJoCo that the
validation makes: :meth:`MujocoAdapter.native_loops` (the library's own loops,
for the peers benchmark), :class:`MujocoJacobianDot` (``mj_jacDot``, for the
second-order sweep) and :class:`MujocoFile` (an MJCF file as MuJoCo compiles
it, the corpus sweep's ground truth).
"""

from __future__ import annotations

import numpy as np

import math

from .base import (REFERENCES, Adapter, FromLocalWorldAligned, Unsupported, file_format,
                   import_peer, matrix_to_quat_wxyz, quat_xyzw_to_matrix,
                   urdf_joint_origins, urdf_kinematics_xml, urdf_mimic_joints)

__all__ = ["MujocoAdapter", "MujocoEqualities", "MujocoFile", "MujocoJacobianDot", "installed", "version"]


class MujocoAdapter(FromLocalWorldAligned, Adapter):
    name = "mujoco"
    tolerance_class = "float64"
    formats = ("urdf", "mjcf")
    follows_mimic = False
    references = REFERENCES

    def __init__(self, path, *, mimic: bool, joint_names=None):
        #: The ``mujoco`` module; ``model`` / ``data`` are its ``MjModel`` / ``MjData``.
        mujoco = self.mujoco = import_peer("mujoco")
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

    def body_id(self, frame: str) -> int:
        """MuJoCo's body id of ``frame`` (0, the world body, for a root link merged into it)."""
        if frame in self._world_alias:
            return 0
        b = self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_BODY, frame)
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
        self.mujoco.mj_kinematics(self.model, self.data)

    def _pose(self, b: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[b].reshape(3, 3)
        T[:3, 3] = self.data.xpos[b]
        return T

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        bodies = [self.body_id(f) for f in frames]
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
        mj, m, d = self.mujoco, self.model, self.data
        b = self.body_id(frame)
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

    def native_loops(self, frames, end_effector) -> dict:
        """MuJoCo's own loops, without this adapter's conversions (the peers benchmark):
        ``{(label, quantity): (prepare, loop)}``; ``prepare(Q)`` converts canonical
        configurations once, ``loop(P)`` runs ``mj_kinematics`` (``"fk"``) or
        ``mj_kinematics`` + ``mj_comPos`` + ``mj_jacBody`` of ``end_effector``
        (``"jacobian"``) over them."""
        mujoco, m, d, b = self.mujoco, self.model, self.data, self.body_id(end_effector)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))

        def prepare(Q):
            return [self.mj_q(q) for q in Q]

        def fk(P):
            for qpos in P:
                d.qpos[:] = qpos
                mujoco.mj_kinematics(m, d)

        def jac(P):
            for qpos in P:
                d.qpos[:] = qpos
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                if m.nv:  # mj_jacBody crashes on nv = 0
                    mujoco.mj_jacBody(m, d, jacp, jacr, b)
        return {("mujoco (mj_kinematics loop)", "fk"): (prepare, fk),
                ("mujoco (mj_kinematics + mj_jacBody loop)", "jacobian"): (prepare, jac)}


class MujocoJacobianDot:
    """MuJoCo's ``mj_jacDot`` at a frame's origin: finite-screw's ``local_world_aligned`` J-dot.

    Built on :class:`MujocoAdapter` (its URDF preparation and ``mj_q``); only
    robots whose moving joints are all 1-DoF, followers independent (MuJoCo's
    mimic equality constraints do not move kinematics; its free and planar
    joints use other velocity coordinates). Sequence: ``mj_kinematics``,
    ``mj_comPos``, ``mj_comVel`` (qvel set), then ``mj_jacDot``.
    """

    def __init__(self, urdf_path, robot):
        if any(t not in ("revolute", "continuous", "prismatic") for t in robot.joint_types) or robot.mimic:
            raise ValueError("mujoco J-dot peer: 1-DoF joints only, followers independent")
        self.adapter = MujocoAdapter(urdf_path, mimic=False, joint_names=list(robot.joint_names))
        self.mujoco, m = self.adapter.mujoco, self.adapter.model
        J = self.mujoco.mjtObj.mjOBJ_JOINT
        # our velocity -> MuJoCo dof, by joint name
        self.dof = np.array([int(m.jnt_dofadr[self.mujoco.mj_name2id(m, J, j.name)]) for j in robot.joints],
                            dtype=int)

    def body(self, frame: str) -> int:
        """MuJoCo's body id of ``frame`` (-1: none)."""
        return self.mujoco.mj_name2id(self.adapter.model, self.mujoco.mjtObj.mjOBJ_BODY, frame)

    def jacobian_dot(self, q, v, frame) -> np.ndarray | None:
        """``(6, nv)`` rows (v; w), or None where MuJoCo has no body of its own for the frame."""
        mj, m, d = self.mujoco, self.adapter.model, self.adapter.data
        b = self.body(frame)
        if b <= 0 or m.nv == 0:
            return None
        d.qpos[:] = self.adapter.mj_q(q)
        d.qvel[:] = 0.0
        d.qvel[self.dof] = v
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_comVel(m, d)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mj.mj_jacDot(m, d, jacp, jacr, d.xpos[b].copy(), b)
        return np.concatenate([jacp, jacr])[:, self.dof]


# ---------------------------------------------------------------------- the corpus sweep's MuJoCo


def installed() -> bool:
    """Whether mujoco can be imported (found without importing it)."""
    import importlib.util

    return importlib.util.find_spec("mujoco") is not None


def version() -> str:
    """The installed mujoco's version."""
    return import_peer("mujoco").__version__


class MujocoFile:
    """One MJCF file as MuJoCo compiles it (the corpus sweep's ground truth),
    with finite-screw's joint coordinates mapped onto its ``qpos``.

    ``m`` / ``d`` are MuJoCo's ``MjModel`` / ``MjData``; ``body_names``,
    ``site_names``, ``joint_names`` are indexed by MuJoCo id; ``source`` is a
    path, or the XML text with ``from_string=True``.

    MuJoCo ids name the unnamed elements the way ``finite_screw.io.mjcf``
    does (``body<i>``, ``joint<i>``, ``site<i>``). Quaternions: MuJoCo writes
    ``w x y z``, we write ``x y z w``. A free joint's linear velocity is in
    the world frame in MuJoCo and in the body frame in ours.
    """

    HINGE_OR_SLIDE = (2, 3)  # mjJNT_SLIDE, mjJNT_HINGE
    FREE, BALL = 0, 1

    def __init__(self, source, *, from_string: bool = False):
        mujoco = import_peer("mujoco")

        #: The ``mujoco`` module.
        self.mujoco = mujoco
        self.m = mujoco.MjModel.from_xml_string(source) if from_string else mujoco.MjModel.from_xml_path(str(source))
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.body_names = [m.body(i).name or f"body{i}" for i in range(m.nbody)]
        self.unnamed_bodies = {f"body{i}" for i in range(m.nbody) if not m.body(i).name}
        self.site_names = [m.site(i).name or f"site{i}" for i in range(m.nsite)]
        self.joint_names = [m.joint(i).name or f"joint{i}" for i in range(m.njnt)]

    @property
    def articulated(self) -> bool:
        return any(t != self.FREE for t in self.m.jnt_type)

    def random_qpos(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration: hinge/slide in range (or +-pi / +-1), random unit quaternions."""
        m = self.m
        q = m.qpos0.copy()
        for j in range(m.njnt):
            a, t = m.jnt_qposadr[j], m.jnt_type[j]
            if t == self.FREE:
                q[a:a + 3] = rng.uniform(-2, 2, 3)
                u = rng.normal(size=4)
                q[a + 3:a + 7] = u / np.linalg.norm(u)
            elif t == self.BALL:
                u = rng.normal(size=4)
                q[a:a + 4] = u / np.linalg.norm(u)
            else:
                lo, hi = m.jnt_range[j] if m.jnt_limited[j] else ((-math.pi, math.pi) if t == 3 else (-1.0, 1.0))
                q[a] = rng.uniform(lo, hi)
        return q

    def to_ours(self, robot, qpos: np.ndarray) -> np.ndarray:
        """MuJoCo's qpos as our q (joints by name)."""
        m = self.m
        q = np.array(robot.neutral, dtype=float)
        slots = {j.name: j.q_slice for j in robot.joints}
        for j in range(m.njnt):
            a, t, s = m.jnt_qposadr[j], m.jnt_type[j], slots[self.joint_names[j]]
            if t == self.FREE:
                q[s] = np.r_[qpos[a:a + 3], qpos[a + 4:a + 7], qpos[a + 3]]
            elif t == self.BALL:
                q[s] = np.r_[qpos[a + 1:a + 4], qpos[a]]
            else:
                q[s] = qpos[a]
        return q

    def evaluate(self, qpos: np.ndarray):
        """Poses ``(nbody + nsite, 4, 4)`` and world Jacobians ``(nbody + nsite, 6, nv)``
        (rows: linear velocity of the frame origin, then angular velocity;
        MuJoCo's dof order)."""
        mj, m, d = self.mujoco, self.m, self.d
        d.qpos[:] = qpos
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        n = m.nbody + m.nsite
        T = np.tile(np.eye(4), (n, 1, 1))
        J = np.zeros((n, 6, m.nv))
        T[:m.nbody, :3, :3] = d.xmat.reshape(-1, 3, 3)
        T[:m.nbody, :3, 3] = d.xpos
        T[m.nbody:, :3, :3] = d.site_xmat.reshape(-1, 3, 3)
        T[m.nbody:, :3, 3] = d.site_xpos
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for i in range(m.nbody):
            mj.mj_jacBody(m, d, jp, jr, i)
            J[i, :3], J[i, 3:] = jp, jr
        for i in range(m.nsite):
            mj.mj_jacSite(m, d, jp, jr, i)
            J[m.nbody + i, :3], J[m.nbody + i, 3:] = jp, jr
        return T, J

    def dof_map(self, robot, qpos: np.ndarray):
        """``(columns, scale)``: our velocity column of each MuJoCo dof, and the
        (nv, nv) matrix ``C`` with ``J_ours = J_mujoco[:, columns] @ C``
        (identity but for free joints: MuJoCo's linear velocity is in the
        world frame, ours in the body frame)."""
        m = self.m
        slots = {j.name: j.v_slice for j in robot.joints}
        perm = np.zeros(m.nv, dtype=int)  # our column -> MuJoCo dof
        C = np.eye(m.nv)
        for j in range(m.njnt):
            s, a, t = slots[self.joint_names[j]], m.jnt_dofadr[j], m.jnt_type[j]
            width = s.stop - s.start
            perm[s] = np.arange(a, a + width)
            if t == self.FREE:
                qa = m.jnt_qposadr[j]
                w, x, y, z = qpos[qa + 3:qa + 7] / np.linalg.norm(qpos[qa + 3:qa + 7])
                C[s.start:s.start + 3, s.start:s.start + 3] = quat_xyzw_to_matrix([x, y, z, w])
        return perm, C


class MujocoEqualities:
    """MuJoCo's equality constraints of a closed-loop MJCF at our ``q`` (the closed-loop
    sweep): ``mj_forward`` fills ``efc_pos`` and ``efc_J``; the equality rows
    (``mjCNSTR_EQUALITY``) come back with ``efc_J``'s columns in our velocity order.
    Joints map by name: a ball's ``qpos`` is ``[qw qx qy qz]``, a free joint's
    ``[x y z qw qx qy qz]``; a free joint's linear velocity is in world axes in MuJoCo
    and in the body's in ours, so those columns are rotated here."""

    def __init__(self, path, robot):
        self.mujoco = mujoco = import_peer("mujoco")
        try:
            self.m = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            raise Unsupported(f"MuJoCo cannot read {path}: {exc}") from exc
        self.d = mujoco.MjData(self.m)
        self.robot = robot
        self.cols = np.zeros(self.m.nv, dtype=int)
        for j in robot.joints:
            mj = self.m.joint(j.name)
            da = int(mj.dofadr[0])
            self.cols[da:da + j.nv] = np.arange(j.v_index, j.v_index + j.nv)

    def mj_q(self, q) -> np.ndarray:
        qpos = np.array(self.m.qpos0)
        for j in self.robot.joints:
            qa = int(self.m.joint(j.name).qposadr[0])
            x = q[j.q_slice]
            if j.type == "ball":
                qpos[qa:qa + 4] = [x[3], x[0], x[1], x[2]]
            elif j.type == "floating":
                qpos[qa:qa + 7] = [x[0], x[1], x[2], x[6], x[3], x[4], x[5]]
            else:
                qpos[qa] = x[0]
        return qpos

    def rows(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``(efc_pos (k,), efc_J (k, nv))`` of the equality rows at our ``q (nq,)``."""
        mujoco, m, d = self.mujoco, self.m, self.d
        d.qpos[:] = self.mj_q(q)
        mujoco.mj_forward(m, d)
        rows = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        J_mj = d.efc_J.reshape(d.nefc, m.nv)[rows] if d.nefc else np.zeros((0, m.nv))
        J = np.zeros((J_mj.shape[0], self.robot.nv))
        J[:, self.cols] = J_mj
        for j in self.robot.joints:
            if j.type == "floating":
                R = d.xmat[m.joint(j.name).bodyid[0]].reshape(3, 3)
                J[:, j.v_index:j.v_index + 3] = J[:, j.v_index:j.v_index + 3] @ R
        return np.array(d.efc_pos[: d.nefc][rows]), J

    def body_names(self) -> list[str]:
        """The model's named bodies other than the world."""
        return [self.m.body(i).name for i in range(1, self.m.nbody) if self.m.body(i).name]

    def body_poses(self, bodies, q=None) -> np.ndarray:
        """``T_world_body (len(bodies), 4, 4)`` at our ``q`` (default: the last ``rows`` call's)."""
        if q is not None:
            self.d.qpos[:] = self.mj_q(q)
            self.mujoco.mj_kinematics(self.m, self.d)
        out = np.tile(np.eye(4), (len(bodies), 1, 1))
        for k, b in enumerate(bodies):
            i = self.m.body(b).id
            out[k, :3, :3] = self.d.xmat[i].reshape(3, 3)
            out[k, :3, 3] = self.d.xpos[i]
        return out
