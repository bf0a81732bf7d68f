"""pybullet (Bullet's multibody, in DIRECT mode) as a peer (docs/peers.md, "pybullet").

- Frames: ``getLinkStates(..., computeForwardKinematics=1)`` reports each link's
  *inertial* frame first (``linkWorldPosition`` / ``Orientation``, indices 0 and 1) and
  its URDF frame at indices 4 and 5 (``worldLinkFramePosition`` / ``Orientation``). The
  base is placed by its inertial frame too (``getBasePositionAndOrientation`` is the
  base's centre of mass). The file handed over has every ``<inertial>`` at its link's
  origin (``base.urdf_kinematics_xml``), so both frames coincide, and the adapter reads
  0 and 1: indices 4 and 5 come back rounded to float32 (errors up to ~4e-7 on panda,
  while 0 and 1 agree to 1e-15; pinned in tests/test_peers_pybullet.py).
- Quaternions ``[x y z w]``. A pybullet "link" is a joint plus its child link, indexed
  by joint; fixed joints keep their links unless ``URDF_MERGE_FIXED_LINKS`` is passed.
- Mimic: ignored (followers are independent joints): ``follows_mimic = False``.
- Jacobians: ``calculateJacobian`` at the link frame's origin in world axes, i.e.
  ``local_world_aligned``; the other two references follow from it and the pose.
  It wants positions for every movable joint and returns only those columns.
- Floating and planar URDF joints: not read (``Unsupported``).
"""

from __future__ import annotations

import os

import numpy as np

from .base import Adapter, FromLocalWorldAligned, import_peer, quat_xyzw_to_matrix
from ._urdf_tree import kinematics_file, read_tree

__all__ = ["PybulletAdapter"]

EXTRA = "peers"


class PybulletAdapter(FromLocalWorldAligned, Adapter):
    name = "pybullet"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = False
    extra = EXTRA
    references = ("world", "local", "local_world_aligned")

    def __init__(self, path, *, mimic: bool, joint_names=None):
        p = self.p = import_peer("pybullet", EXTRA)
        tree = read_tree(path, self.name, refuse_mimic=mimic)
        self.client = p.connect(p.DIRECT)
        tmp = kinematics_file(path)
        try:
            self.body = p.loadURDF(tmp, useFixedBase=True, physicsClientId=self.client)
        finally:
            os.unlink(tmp)
        c, b = self.client, self.body
        self.root = p.getBodyInfo(b, physicsClientId=c)[0].decode()
        self._link = {self.root: -1}
        self._joint_index, native = {}, {}
        self.lower, self.upper = None, None
        limits = {}
        kinds = tree.moving(mimic=False)
        for i in range(p.getNumJoints(b, physicsClientId=c)):
            info = p.getJointInfo(b, i, physicsClientId=c)
            jname, jtype, link = info[1].decode(), info[2], info[12].decode()
            self._link[link] = i
            if jtype in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC):
                native[jname] = kinds.get(jname, "revolute" if jtype == p.JOINT_REVOLUTE else "prismatic")
                self._joint_index[jname] = i
                limits[jname] = (info[8], info[9])
        self._adopt_order(native, joint_names)
        self.frame_names = list(self._link)
        # calculateJacobian's columns: the movable joints in pybullet's index order.
        movable = sorted(self._joint_index, key=self._joint_index.get)
        self._movable = movable
        self._cols = np.array([self._v0[j] for j in movable], dtype=int)
        self._perm = np.array([self._q0[j] for j in movable], dtype=int)
        self.lower, self.upper = np.full(self.nq, -np.inf), np.full(self.nq, np.inf)
        for j, (lo, hi) in limits.items():
            if hi >= lo and native[j] != "continuous":  # continuous: lower 0 > upper -1
                self.lower[self._q0[j]], self.upper[self._q0[j]] = lo, hi

    def __del__(self):
        try:
            self.p.disconnect(physicsClientId=self.client)
        except Exception:
            pass

    def _set(self, q):
        p, c, b = self.p, self.client, self.body
        for j, x in zip(self._movable, q[self._perm]):
            p.resetJointState(b, self._joint_index[j], float(x), physicsClientId=c)

    def _poses(self, frames):
        p, c, b = self.p, self.client, self.body
        links = [self._link[f] for f in frames]
        moving = [i for i in links if i >= 0]
        states = dict(zip(moving, p.getLinkStates(b, moving, computeForwardKinematics=1,
                                                   physicsClientId=c))) if moving else {}
        out = np.tile(np.eye(4), (len(frames), 1, 1))
        for k, i in enumerate(links):
            if i < 0:
                pos, quat = p.getBasePositionAndOrientation(b, physicsClientId=c)
            else:
                pos, quat = states[i][0], states[i][1]  # not [4], [5]: float32 (docstring)
            out[k, :3, :3] = quat_xyzw_to_matrix(np.asarray(quat))
            out[k, :3, 3] = pos
        return out

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        out = np.empty((Q.shape[0], len(frames), 4, 4))
        for n, q in enumerate(Q):
            self._set(q)
            out[n] = self._poses(frames)
        return out

    def _jacobian_lwa(self, Q, frame):
        p, c, b = self.p, self.client, self.body
        i = self._link[frame]
        J, T = np.zeros((Q.shape[0], 6, self.nv)), np.empty((Q.shape[0], 4, 4))
        zeros = [0.0] * len(self._movable)
        for n, q in enumerate(Q):
            self._set(q)
            T[n] = self._poses([frame])[0]
            if i < 0 or not self._movable:
                continue  # the fixed base: nothing moves it
            lin, ang = p.calculateJacobian(b, i, [0.0, 0.0, 0.0], [float(x) for x in q[self._perm]],
                                           zeros, zeros, physicsClientId=c)
            J[n][:, self._cols] = np.vstack([np.asarray(lin), np.asarray(ang)])
        return J, T

    def native_loops(self, frames, end_effector) -> dict:
        """pybullet's own loop: ``resetJointState`` per joint then one ``getLinkStates``
        (it has no batch API), and ``calculateJacobian``."""
        p, c, b = self.p, self.client, self.body
        idx = [self._joint_index[j] for j in self._movable]
        links = [self._link[f] for f in frames if self._link[f] >= 0]
        ee = self._link[end_effector]
        zeros = [0.0] * len(idx)

        def prepare(Q):
            return [[float(x) for x in q] for q in np.asarray(Q)[:, self._perm]]

        def fk(P):
            for q in P:
                for i, x in zip(idx, q):
                    p.resetJointState(b, i, x, physicsClientId=c)
                p.getLinkStates(b, links, computeForwardKinematics=1, physicsClientId=c)

        def jac(P):
            for q in P:
                for i, x in zip(idx, q):
                    p.resetJointState(b, i, x, physicsClientId=c)
                p.calculateJacobian(b, ee, [0.0, 0.0, 0.0], q, zeros, zeros, physicsClientId=c)

        out = {("pybullet (resetJointState + getLinkStates)", "fk"): (prepare, fk)}
        if ee >= 0 and idx:
            out["pybullet (calculateJacobian)", "jacobian"] = (prepare, jac)
        return out
