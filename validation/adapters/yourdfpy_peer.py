"""yourdfpy (URDF on a trimesh scene graph) as a peer (docs/peers.md, "yourdfpy").

- Frames: ``get_transform(link, base_frame)`` on its scene graph, after
  ``update_cfg``; every link is a node, fixed joints included. FK only: it has no
  Jacobian (the tables say so).
- Mimic: followed (``multiplier * leader + offset``), but only from an *actuated*
  leader: the follower of a follower is set to ``0 + offset`` with a logged warning
  (pinned by robots/probes/mimic_chain.urdf).
- Floating and planar joints: its forward kinematics keeps them at their fixed
  ``<origin>``, and ``update_cfg`` cannot even set a floating joint's six coordinates
  (a numpy shape mismatch): refused here (``Unsupported``).
- Prismatic axes are not normalised (``q * axis``): ``<axis xyz="0 0 2"/>`` moves
  twice as far as URDF means (pinned by robots/probes/prismatic_axis_2.urdf); revolute
  axes are (``rotation_matrix`` normalises).
- The file is loaded without meshes (``load_meshes=False``).
"""

from __future__ import annotations

import io
import logging

import numpy as np

from .base import Adapter, import_peer, urdf_kinematics_xml
from ._urdf_tree import read_tree

__all__ = ["YourdfpyAdapter"]

EXTRA = "peers"


class YourdfpyAdapter(Adapter):
    name = "yourdfpy"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = True
    extra = EXTRA
    references = ()

    def __init__(self, path, *, mimic: bool, joint_names=None):
        yourdfpy = self.yourdfpy = import_peer("yourdfpy", EXTRA)
        tree = read_tree(path, self.name)
        xml = urdf_kinematics_xml(path, strip_mimic=not mimic)
        logging.getLogger("yourdfpy").setLevel(logging.ERROR)
        self.urdf = yourdfpy.URDF.load(io.StringIO(xml), build_scene_graph=True, load_meshes=False,
                                       build_collision_scene_graph=False, load_collision_meshes=False)
        kinds = tree.moving(mimic=mimic)
        names = list(self.urdf.actuated_joint_names)
        self._adopt_order({n: kinds.get(n, "revolute") for n in names}, joint_names)
        self._perm = np.array([self._q0[n] for n in names], dtype=int)
        self.root = self.urdf.base_link
        self.frame_names = [self.root] + [lk for lk in tree.links if lk != self.root]

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        out = np.empty((Q.shape[0], len(frames), 4, 4))
        for n, q in enumerate(Q):
            self.urdf.update_cfg(q[self._perm])
            for k, f in enumerate(frames):
                out[n, k] = self.urdf.get_transform(f, self.root)
        return out

    def native_loops(self, frames, end_effector) -> dict:
        """yourdfpy's own calls: ``update_cfg`` then ``get_transform`` per frame (no batch API)."""
        urdf, root = self.urdf, self.root

        def prepare(Q):
            return np.ascontiguousarray(np.asarray(Q)[:, self._perm])

        def fk(P):
            for q in P:
                urdf.update_cfg(q)
                for f in frames:
                    urdf.get_transform(f, root)

        return {("yourdfpy (update_cfg + get_transform)", "fk"): (prepare, fk)}
