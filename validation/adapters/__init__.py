"""One adapter per kinematics system, all behind the same small interface.

The harness never talks to finite-screw, Pinocchio or pytorch-kinematics
directly: it asks an :class:`Adapter` for forward kinematics and Jacobians in
one *canonical* joint order and gets float64 numpy arrays back.  Everything
that differs between the systems (joint order, how a continuous joint or a
free-flyer is stored, which Jacobian frames exist, mimic joints, float32
parsing) is reconciled here and nowhere else.

Canonical layout
----------------
``joint_names`` lists the moving joints in the order of the finite-screw model
(depth-first from the root, children in file order; mimic followers left out
when ``mimic=True``).  Each joint owns a slice of ``q`` and of ``v``:

=============================  ======================  =====
joint type                     q                       v
=============================  ======================  =====
revolute, continuous, prismatic  one value (angle or m)  1
floating                       ``x y z qx qy qz qw``   6
planar                         ``x y theta``           3
=============================  ======================  =====

Jacobians have rows ``(v; w)`` and Pinocchio's meaning of ``world``,
``local`` and ``local_world_aligned`` (see ``shared/THEORY.md`` section (d)).
Every adapter maps joints **by name**, because the systems order the joints
of a tree differently.
"""

from __future__ import annotations

import importlib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = [
    "SYSTEMS",
    "REFERENCES",
    "Adapter",
    "FiniteScrewAdapter",
    "PinocchioAdapter",
    "PytorchKinematicsAdapter",
    "load_adapter",
    "urdf_mimic_joints",
    "q_width",
    "v_width",
]

SYSTEMS = ("finite-screw", "pinocchio", "pytorch-kinematics")
REFERENCES = ("world", "local", "local_world_aligned")

# Width of one joint's slice of q and of v in the canonical layout.
_NQ = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 7, "planar": 3}
_NV = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 6, "planar": 3}


def q_width(joint_type: str) -> int:
    return _NQ[joint_type]


def v_width(joint_type: str) -> int:
    return _NV[joint_type]


def _offsets(widths) -> list[int]:
    """Start index of each slice, for consecutive slices of the given widths."""
    return list(np.concatenate([[0], np.cumsum(widths)])[:-1].astype(int))


def _import(module: str):
    """Import a heavy peer lazily, telling the user which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            f"the validation harness needs {module!r}: "
            "pip install 'finite-screw[validation]'"
        ) from exc


def urdf_mimic_joints(urdf_path) -> dict[str, str]:
    """``{follower: leader}`` for every ``<joint><mimic joint=...>`` in a URDF.

    Read straight from the XML, independently of all three systems, so the
    harness can decide *before* loading anything whether a "followed" run is
    meaningful for pytorch-kinematics (which cannot follow mimic joints).
    """
    try:
        root = ET.parse(str(urdf_path)).getroot()
    except ET.ParseError:
        return {}  # not XML: every system will report its own load failure
    out = {}
    for joint in root.findall("joint"):  # not the <joint> of a <transmission>
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("type") != "fixed":
            out[joint.get("name")] = mimic.get("joint")
    return out


class Adapter:
    """The interface the harness uses; one subclass per system.

    Attributes every adapter sets:

    - ``name``: ``'finite-screw'``, ``'pinocchio'`` or ``'pytorch-kinematics'``.
    - ``joint_names``: the canonical joint order of ``Q``'s columns.
    - ``joint_types``: parallel to ``joint_names`` (see the module docstring).
    - ``lower``, ``upper``: ``(nq,)`` position limits in the canonical layout,
      ``±inf`` where there is none.
    - ``frame_names``: the link frames it can report.
    - ``references``: the Jacobian references it supports.
    - ``precision``: the precision it actually reached.
    """

    name: str
    joint_names: list[str]
    joint_types: list[str]
    lower: np.ndarray
    upper: np.ndarray
    frame_names: list[str]
    references: tuple[str, ...]
    precision: str

    @property
    def nq(self) -> int:
        return sum(_NQ[t] for t in self.joint_types)

    @property
    def nv(self) -> int:
        return sum(_NV[t] for t in self.joint_types)

    def fk(self, Q: np.ndarray, frames: list[str]) -> np.ndarray:
        """``Q (N, nq)`` canonical -> ``(N, len(frames), 4, 4)`` float64."""
        raise NotImplementedError

    def jacobian(self, Q: np.ndarray, frame: str, reference: str) -> np.ndarray:
        """``Q (N, nq)`` canonical -> ``(N, 6, nv)``, rows ``(v; w)``."""
        raise NotImplementedError

    # Helpers shared by the subclasses -------------------------------------

    def _adopt_order(self, native: dict[str, str], joint_names) -> None:
        """Take the canonical order (or the native one when none is given).

        ``native`` maps this system's joint names to their canonical types.
        The two sets must be equal: a missing or extra joint means the
        systems disagree on the model itself, and comparing numbers would
        be meaningless.
        """
        if joint_names is None:
            joint_names = list(native)
        joint_names = list(joint_names)
        missing = [j for j in joint_names if j not in native]
        extra = [j for j in native if j not in set(joint_names)]
        if missing or extra:
            raise ValueError(
                f"{self.name}: its moving joints differ from the canonical ones "
                f"(not in {self.name}: {missing}; only in {self.name}: {extra})"
            )
        self.joint_names = joint_names
        self.joint_types = [native[j] for j in joint_names]
        self._q0 = dict(zip(joint_names, _offsets([_NQ[t] for t in self.joint_types])))
        self._v0 = dict(zip(joint_names, _offsets([_NV[t] for t in self.joint_types])))

    def _check_Q(self, Q) -> np.ndarray:
        Q = np.asarray(Q, dtype=np.float64)
        if Q.ndim != 2 or Q.shape[1] != self.nq:
            raise ValueError(f"{self.name}: Q must be (N, {self.nq}), got {Q.shape}")
        return Q

    def _check_reference(self, reference: str) -> None:
        if reference not in self.references:
            raise ValueError(
                f"{self.name} has no {reference!r} Jacobian (it has {self.references})"
            )

    def _check_frames(self, frames) -> None:
        known = set(self.frame_names)
        unknown = [f for f in frames if f not in known]
        if unknown:
            raise KeyError(f"{self.name}: unknown frames {unknown}")


# --------------------------------------------------------------------------
# finite-screw


class FiniteScrewAdapter(Adapter):
    """The system under test; its model defines the canonical layout."""

    name = "finite-screw"
    references = REFERENCES
    precision = "float64"

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        from finite_screw import Robot  # the lead's module; imported late on purpose

        self.robot = Robot.from_urdf(str(urdf_path), mimic=mimic)
        native = dict(zip(self.robot.joint_names, self.robot.joint_types))
        self._adopt_order(native, joint_names)
        self.frame_names = list(self.robot.frame_names)
        # Permutation from canonical q / v to the robot's own q / v.  It is
        # the identity whenever the canonical order came from this model.
        own_q = dict(zip(self.robot.joint_names,
                         _offsets([_NQ[t] for t in self.robot.joint_types])))
        own_v = dict(zip(self.robot.joint_names,
                         _offsets([_NV[t] for t in self.robot.joint_types])))
        self._q_perm = np.concatenate([
            own_q[j] + np.arange(_NQ[t]) for j, t in zip(self.joint_names, self.joint_types)
        ]).astype(int) if self.joint_names else np.zeros(0, int)
        self._v_perm = np.concatenate([
            own_v[j] + np.arange(_NV[t]) for j, t in zip(self.joint_names, self.joint_types)
        ]).astype(int) if self.joint_names else np.zeros(0, int)
        lower = np.asarray(self.robot.lower, dtype=np.float64)
        upper = np.asarray(self.robot.upper, dtype=np.float64)
        self.lower, self.upper = lower[self._q_perm], upper[self._q_perm]

    def _own_q(self, Q):
        out = np.empty_like(Q)
        out[:, self._q_perm] = Q
        return out

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        idx = [self.robot.frame_index(f) for f in frames]
        T = np.asarray(self.robot.forward_kinematics(self._own_q(Q)), dtype=np.float64)
        return T[:, idx]

    def jacobian(self, Q, frame, reference):
        Q = self._check_Q(Q)
        self._check_reference(reference)
        self._check_frames([frame])
        J = np.asarray(self.robot.jacobian(self._own_q(Q), frame, reference=reference),
                       dtype=np.float64)
        return J[:, :, self._v_perm]


# --------------------------------------------------------------------------
# Pinocchio

# Pinocchio joint model short names -> canonical type.  Unaligned variants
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
}


class PinocchioAdapter(Adapter):
    """Pinocchio built from the URDF, joints mapped by name.

    Conversions to Pinocchio's own ``q``:

    - continuous joint: one angle -> ``(cos, sin)`` (Pinocchio nq=2, nv=1);
    - free-flyer: ``x y z qx qy qz qw``, the same order as the canonical one;
    - planar: ``x y theta`` -> ``x y cos sin``;
    - ``mimic=True``: a follower is a ``JointModelMimic`` with nq = nv = 0
      whose ``idx_q``/``idx_v`` point at its leader; Pinocchio adds the
      follower's motion (times the multiplier) into the leader's Jacobian
      column, so the follower simply has no column of its own.
    """

    name = "pinocchio"
    references = REFERENCES
    precision = "float64"

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        pin = self._pin = _import("pinocchio")
        model = self.model = pin.buildModelFromUrdf(str(urdf_path), mimic=mimic)
        self.data = model.createData()
        self._joint = {}  # name -> pinocchio JointModel
        native = {}
        for i in range(1, model.njoints):  # joint 0 is the universe
            joint = model.joints[i]
            if joint.nq == 0:  # a mimic follower: no coordinate of its own
                continue
            kind = joint.shortname()
            if kind not in _PIN_TYPES:
                raise ValueError(f"pinocchio: joint {model.names[i]!r} has "
                                 f"unsupported type {kind}")
            native[model.names[i]] = _PIN_TYPES[kind]
            self._joint[model.names[i]] = joint
        self._adopt_order(native, joint_names)
        self.frame_names = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        self._refs = {
            "world": pin.ReferenceFrame.WORLD,
            "local": pin.ReferenceFrame.LOCAL,
            "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        }
        self.lower = np.full(self.nq, -np.inf)
        self.upper = np.full(self.nq, np.inf)
        for name, kind in zip(self.joint_names, self.joint_types):
            if kind in ("revolute", "prismatic"):
                j, k = self._joint[name].idx_q, self._q0[name]
                self.lower[k] = model.lowerPositionLimit[j]
                self.upper[k] = model.upperPositionLimit[j]
        # Canonical v column -> Pinocchio v column, for the Jacobians.
        self._v_index = np.array([
            self._joint[n].idx_v + k for n, t in zip(self.joint_names, self.joint_types)
            for k in range(_NV[t])
        ], dtype=int)

    def frame_id(self, frame: str) -> int:
        # getFrameId answers nframes for an unknown name instead of raising.
        fid = self.model.getFrameId(frame, self._pin.FrameType.BODY)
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
            else:  # revolute, prismatic (1 value) or floating (7, same order)
                out[:, j:j + _NQ[kind]] = Q[:, k:k + _NQ[kind]]
        return out

    def fk(self, Q, frames):
        pin, model, data = self._pin, self.model, self.data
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
        pin, model, data = self._pin, self.model, self.data
        fid, ref = self.frame_id(frame), self._refs[reference]
        Qp = self.pin_q(Q)
        out = np.empty((Qp.shape[0], 6, self.nv))
        for n, q in enumerate(Qp):
            J = pin.computeFrameJacobian(model, data, q, fid, ref)
            out[n] = J[:, self._v_index]
        return out


# --------------------------------------------------------------------------
# pytorch-kinematics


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
    references = ("local_world_aligned",)

    def __init__(self, urdf_path, *, mimic: bool, joint_names=None):
        torch = self._torch = _import("torch")
        pk = self._pk = _import("pytorch_kinematics")
        urdf_types = {j.get("name"): j.get("type")
                      for j in ET.parse(str(urdf_path)).getroot().findall("joint")}
        for joint, kind in urdf_types.items():
            if kind in ("floating", "planar"):  # its parser dies on a bare KeyError
                raise ValueError(f"pytorch-kinematics has no {kind!r} joint ({joint!r})")
        followers = urdf_mimic_joints(urdf_path)
        if mimic and followers:
            raise ValueError(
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


_ADAPTERS = {
    "finite-screw": FiniteScrewAdapter,
    "pinocchio": PinocchioAdapter,
    "pytorch-kinematics": PytorchKinematicsAdapter,
}


def load_adapter(system: str, urdf_path, *, mimic: bool, joint_names=None) -> Adapter:
    """Load ``urdf_path`` into ``system``; raises whatever the system raises.

    ``joint_names`` fixes the canonical order (the harness passes the
    finite-screw model's); ``None`` keeps the system's own order.
    """
    if system not in _ADAPTERS:
        raise ValueError(f"unknown system {system!r}; choose from {SYSTEMS}")
    return _ADAPTERS[system](urdf_path, mimic=mimic, joint_names=joint_names)
