"""urchin (the maintained fork of urdfpy) as a peer (docs/peers.md, "urchin").

- Frames: ``link_fk_batch(cfgs, use_names=True)``, every link's pose in the base
  link's frame for a whole batch, fixed joints included; FK only (no Jacobian).
- Mimic: followed, but only from a leader that has a value: a follower of a follower
  gets *nothing* (its origin alone, the offset dropped too; pinned by
  robots/probes/mimic_chain.urdf).
- Axes are normalised; an axis of norm < 1e-4 silently becomes x.
- Planar joints are two translations (no rotation, unlike URDF's three DoF) and the
  batch path has neither planar nor floating joints: both refused (``Unsupported``).
"""

from __future__ import annotations

import os

import numpy as np

from .base import Adapter, import_peer
from ._urdf_tree import kinematics_file, read_tree

__all__ = ["UrchinAdapter"]

EXTRA = "peers"


class UrchinAdapter(Adapter):
    name = "urchin"
    tolerance_class = "float64"
    formats = ("urdf",)
    follows_mimic = True
    extra = EXTRA
    references = ()

    def __init__(self, path, *, mimic: bool, joint_names=None):
        urchin = self.urchin = import_peer("urchin", EXTRA)
        tree = read_tree(path, self.name)
        tmp = kinematics_file(path, strip_mimic=not mimic)
        try:
            self.urdf = urchin.URDF.load(tmp, lazy_load_meshes=True)
        finally:
            os.unlink(tmp)
        kinds = tree.moving(mimic=mimic)
        names = list(self.urdf.actuated_joint_names)
        self._adopt_order({n: kinds.get(n, "revolute") for n in names}, joint_names)
        self.root = self.urdf.base_link.name
        self.frame_names = [self.root] + [lk for lk in tree.links if lk != self.root]
        limits = {j.name: j.limit for j in self.urdf.joints}
        self.lower, self.upper = np.full(self.nq, -np.inf), np.full(self.nq, np.inf)
        for n, kind in zip(self.joint_names, self.joint_types):
            lim = limits.get(n)
            if kind != "continuous" and lim is not None and lim.lower is not None and lim.upper is not None:
                self.lower[self._q0[n]], self.upper[self._q0[n]] = lim.lower, lim.upper

    def _cfgs(self, Q):
        return {n: np.ascontiguousarray(Q[:, self._q0[n]]) for n in self.joint_names}

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        poses = self.urdf.link_fk_batch(cfgs=self._cfgs(Q), links=list(frames), use_names=True)
        return np.stack([poses[f] for f in frames], axis=1)

    def native_loops(self, frames, end_effector) -> dict:
        """urchin's own batch call, ``link_fk_batch`` on every frame."""
        urdf = self.urdf

        def prepare(Q):
            return self._cfgs(np.asarray(Q, dtype=np.float64))

        def fk(P):
            urdf.link_fk_batch(cfgs=P, links=list(frames), use_names=True)

        return {("urchin (link_fk_batch)", "fk"): (prepare, fk)}
