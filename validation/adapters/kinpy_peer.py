"""kinpy (pure numpy, pytorch-kinematics' ancestor) as a peer (docs/peers.md, "kinpy").

- Frames: ``Chain.forward_kinematics`` returns every link's ``Transform`` (a
  scalar-first quaternion ``[w x y z]`` and a position) in the root link's frame;
  fixed joints keep their links.
- Default axis: a moving joint without ``<axis>`` turns about **z** (its ``Joint``
  defaults to ``[0, 0, 1]``), not URDF's x (``<axis>`` absent means ``1 0 0``): such a
  file is refused (``Unsupported``) rather than compared, and the probe pins it.
- ``continuous`` is read as ``revolute``; limits are not kept (``lower``/``upper``
  stay unbounded). Floating and planar joints: its parser has none (``Unsupported``).
- Mimic: ignored (``follows_mimic = False``).
- Jacobians: ``SerialChain.jacobian``, the chain's end in the root's axes, i.e.
  ``local_world_aligned``, one ``SerialChain`` per frame; the other two references
  follow from it and the pose. Joints off the frame's path get zero columns.
"""

from __future__ import annotations

import contextlib
import io
import xml.etree.ElementTree as ET

import numpy as np

from .base import Adapter, FromLocalWorldAligned, Unsupported, import_peer, urdf_kinematics_xml
from ._urdf_tree import read_tree

__all__ = ["KinpyAdapter", "missing_axes"]

EXTRA = "peers"


def missing_axes(path) -> list[str]:
    """The moving joints of a URDF that have no ``<axis>`` (URDF's default: x)."""
    return [j.get("name") for j in ET.parse(str(path)).getroot().findall("joint")
            if j.get("type") not in ("fixed", "floating", "planar") and j.find("axis") is None]


def _wxyz_pos_to_matrix(rot, pos) -> np.ndarray:
    w, x, y, z = np.asarray(rot, float) / np.linalg.norm(rot)
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = pos
    return T


class KinpyAdapter(FromLocalWorldAligned, Adapter):
    name = "kinpy"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = False
    extra = EXTRA
    references = ("world", "local", "local_world_aligned")

    def __init__(self, path, *, mimic: bool, joint_names=None):
        kp = self.kp = import_peer("kinpy", EXTRA)
        tree = read_tree(path, self.name, refuse_mimic=mimic)
        no_axis = missing_axes(path)
        if no_axis:
            raise Unsupported(f"kinpy turns a joint without <axis> about z, URDF says x: {no_axis[:3]}")
        with contextlib.redirect_stderr(io.StringIO()):  # a line per unknown tag
            self.xml = urdf_kinematics_xml(path)
            self.chain = kp.build_chain_from_urdf(self.xml)
        kinds = tree.moving(mimic=False)
        names = list(self.chain.get_joint_parameter_names())
        self._adopt_order({n: kinds.get(n, "revolute") for n in names}, joint_names)
        self.root = tree.root
        self.frame_names = [tree.root] + [lk for lk in tree.links if lk != tree.root]
        self._serial = {}

    def _th(self, q):
        return {n: float(q[self._q0[n]]) for n in self.joint_names}

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        out = np.empty((Q.shape[0], len(frames), 4, 4))
        for n, q in enumerate(Q):
            poses = self.chain.forward_kinematics(self._th(q))
            for k, f in enumerate(frames):
                t = poses[f]
                out[n, k] = _wxyz_pos_to_matrix(t.rot, t.pos)
        return out

    def _serial_chain(self, frame):
        if frame not in self._serial:
            with contextlib.redirect_stderr(io.StringIO()):
                serial = import_peer("kinpy.chain", EXTRA).SerialChain(self.chain, frame + "_frame")
            names = list(serial.get_joint_parameter_names())
            self._serial[frame] = (serial, np.array([self._v0[j] for j in names], dtype=int),
                                   np.array([self._q0[j] for j in names], dtype=int))
        return self._serial[frame]

    def _jacobian_lwa(self, Q, frame):
        J = np.zeros((Q.shape[0], 6, self.nv))
        if frame == self.root:
            return J, np.tile(np.eye(4), (Q.shape[0], 1, 1))
        serial, cols, qcols = self._serial_chain(frame)
        T = np.empty((Q.shape[0], 4, 4))
        for n, q in enumerate(Q):
            th = list(q[qcols])
            t = serial.forward_kinematics(th)  # the frame's chain only, not the whole tree
            T[n] = _wxyz_pos_to_matrix(t.rot, t.pos)
            if len(cols):
                J[n][:, cols] = serial.jacobian(th)
        return J, T

    def native_loops(self, frames, end_effector) -> dict:
        """kinpy's own calls, one configuration at a time (it has no batch API)."""
        names = list(self.joint_names)
        serial, cols, qcols = self._serial_chain(end_effector)

        def prepare(Q):
            return [dict(zip(names, (float(x) for x in q))) for q in np.asarray(Q)]

        def prepare_serial(Q):
            return [list(q) for q in np.asarray(Q)[:, qcols]]

        def fk(P):
            for th in P:
                self.chain.forward_kinematics(th)

        def jac(P):
            for th in P:
                serial.jacobian(th)

        return {("kinpy (Chain.forward_kinematics)", "fk"): (prepare, fk),
                ("kinpy (SerialChain.jacobian)", "jacobian"): (prepare_serial, jac)}
