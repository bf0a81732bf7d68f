"""pytorch-kinematics, built as precisely as its API allows (docs/peers.md)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .base import Adapter, Unsupported, import_peer as _import, urdf_mimic_joints

__all__ = ["PytorchKinematicsAdapter"]


class PytorchKinematicsAdapter(Adapter):
    """pytorch-kinematics, built as precisely as its API allows.

    Its URDF parser builds every joint and link offset in float32 (the rpy
    tensor and ``Transform3d`` default to float32), and
    ``build_chain_from_urdf`` takes no dtype; ``chain.to(float64)`` only
    widens those already-rounded numbers.  So it computes in float64 on
    float32 data.  ``precision`` says what was actually reached, found by
    checking whether the offsets it holds are float32-representable.

    - Jacobians: only ``local_world_aligned`` (what ``SerialChain.jacobian``
      returns); one ``SerialChain`` per frame, built once and cached; joints
      off the frame's path get zero columns.
    - Mimic joints: it ignores ``<mimic>`` (every follower is an independent
      DoF), so it refuses ``mimic=True`` on a URDF that has mimic joints.
    - Floating / planar joints: not supported by its parser (load failure).
    """

    name = "pytorch-kinematics"
    tolerance_class = "float32-parse"
    formats = ("urdf",)
    follows_mimic = False
    references = ("local_world_aligned",)

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        torch = self._torch = _import("torch")
        pk = self._pk = _import("pytorch_kinematics")
        urdf_types = {j.get("name"): j.get("type")
                      for j in ET.parse(str(urdf_path)).getroot().findall("joint")}
        for joint, kind in urdf_types.items():
            if kind in ("floating", "planar"):  # its parser dies on a bare KeyError
                raise Unsupported(f"pytorch-kinematics has no {kind!r} joint ({joint!r})")
        followers = urdf_mimic_joints(urdf_path)
        if mimic and followers:
            raise Unsupported(
                "pytorch-kinematics cannot follow mimic joints (it treats "
                f"{sorted(followers)} as independent DoFs)"
            )
        # Its parser writes a stderr line for every tag it does not know
        # (transmissions, gazebo, ...); they say nothing about kinematics.
        core = _import("pytorch_kinematics.urdf_parser_py.xml_reflection.core")
        saved, core.on_error = core.on_error, lambda message: None
        try:
            chain = pk.build_chain_from_urdf(Path(urdf_path).read_bytes())
        finally:
            core.on_error = saved
        self.chain = chain.to(dtype=torch.float64)
        names = list(self.chain.get_joint_parameter_names())
        # pytorch-kinematics maps 'continuous' to 'revolute'; recover the
        # URDF type so that the sampler treats both alike across systems.
        native = {n: urdf_types.get(n, "revolute") for n in names}
        self._adopt_order(native, joint_names)
        self._native = names
        self._perm = np.array([self._q0[n] for n in names], dtype=int)
        self.frame_names = list(self.chain.get_frame_names(exclude_fixed=False))
        self.root = self.chain._root.name
        low, high = self.chain.get_joint_limits()
        self.lower = np.full(self.nq, -np.inf)
        self.upper = np.full(self.nq, np.inf)
        for n, lo, hi in zip(names, low, high):
            if native[n] != "continuous":
                self.lower[self._q0[n]], self.upper[self._q0[n]] = lo, hi
        self.precision = f"{self._parse_dtype()} parse, float64 compute"
        self._serial = {}

    def _parse_dtype(self) -> str:
        """'float32' if every stored offset is exactly a float32 number."""
        mats = [m for m in self.chain.joint_offsets + self.chain.link_offsets if m is not None]
        if not mats:
            return "float64"
        values = np.concatenate([m.detach().cpu().numpy().ravel() for m in mats])
        return "float32" if np.array_equal(values.astype(np.float32), values) else "float64"

    def _native_th(self, Q):
        Q = self._check_Q(Q)
        return self._torch.as_tensor(Q[:, self._perm], dtype=self._torch.float64)

    def fk(self, Q, frames):
        self._check_frames(frames)
        th = self._native_th(Q)
        with self._torch.no_grad():
            poses = self.chain.forward_kinematics(th, self.chain.get_frame_indices(*frames))
        return np.stack([poses[f].get_matrix().cpu().numpy() for f in frames], axis=1)

    def _serial_chain(self, frame):
        if frame not in self._serial:
            serial = self._pk.SerialChain(self.chain, end_frame_name=frame,
                                          root_frame_name=self.root,
                                          dtype=self._torch.float64)
            names = serial.get_joint_parameter_names()
            cols = np.array([self._v0[n] for n in names], dtype=int)
            self._serial[frame] = (serial, cols)
        return self._serial[frame]

    def jacobian(self, Q, frame, reference):
        self._check_reference(reference)
        self._check_frames([frame])
        Q = self._check_Q(Q)
        serial, cols = self._serial_chain(frame)
        out = np.zeros((Q.shape[0], 6, self.nv))
        if len(cols):  # the root, or a frame with only fixed joints above it
            th = self._torch.as_tensor(Q[:, cols], dtype=self._torch.float64)
            with self._torch.no_grad():
                out[:, :, cols] = serial.jacobian(th).cpu().numpy()
        return out
