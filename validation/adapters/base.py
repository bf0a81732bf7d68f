"""The adapter protocol: what the harness asks of every kinematics system.

An adapter is a class. The harness never calls a library directly; it
instantiates the class once per robot and mimic mode and then asks it for
poses and Jacobians in finite-screw's joint layout. Ours (finite-screw,
Pinocchio, pytorch-kinematics, MuJoCo, Drake) and a third party's are treated
exactly alike: same load failures, skips, tolerances and outlier votes.

Class attributes (read before loading)
--------------------------------------
``name``
    The system's label in every table (``"my-fk"``).
``tolerance_class``
    ``"float64"`` (parses and computes in float64: held to 1e-10 FK and 1e-9
    Jacobians) or ``"float32-parse"`` (rounds the file's numbers to float32,
    like pytorch-kinematics: 1e-5). The numbers live in ONE place,
    ``finite_screw.validation.compare.TOLERANCE_CLASSES``.
``formats``
    The file formats it reads: ``("urdf",)``, ``("urdf", "mjcf")``. On any
    other the harness records a skip, with the reason.
``follows_mimic``
    Whether it can drive mimic followers from their leaders. If not, it is
    skipped in the ``followed`` mode of a robot that has mimic joints.
``extra``
    The pip extra that installs it (named in the ImportError when missing).

The constructor (the *load*)
----------------------------
``Adapter(path, *, mimic: bool, joint_names: list[str] | None)``.
``path`` is the model file; ``mimic`` says whether followers follow;
``joint_names`` is finite-screw's q order (``None``: keep your own). Map joints
**by name**: column ``k`` of ``Q`` belongs to ``joint_names[k]``'s slice,
whose width is its kind's (``finite_screw.model.KINDS``):

=======================  =========================  =============================
kind                     q                          v (Jacobian columns)
=======================  =========================  =============================
revolute, continuous     one angle (rad)            1
prismatic                one length (m)             1
floating                 ``x y z qx qy qz qw``      6: linear, angular, both in
                                                    the joint's child frame
planar                   ``x y theta``              3: ``vx vy wz``, child frame
ball                     ``qx qy qz qw``            3: angular, child frame
=======================  =========================  =============================

After loading, the instance has ``joint_names`` and ``joint_types`` (the
canonical kinds above, parallel lists), ``frame_names`` (the link/body frames
it can report, named as in the file: report every link, since only the frames
every system reports are compared, and the others are listed in the notes), ``references`` (the Jacobian
references it supports, a subset of ``("world", "local",
"local_world_aligned")``), and optionally ``lower``/``upper`` ``(nq,)``.

- A model it cannot represent: raise :class:`Unsupported` with the reason
  (recorded as a skip). Any other exception is a recorded load failure.
- A missing library: raise ``ImportError`` naming the extra (use
  :func:`import_peer`).

The calls
---------
``fk(Q, frames) -> (N, len(frames), 4, 4)``
    ``Q`` is ``(N, nq)`` float64; each pose is the frame in the model's root
    frame, metres.
``jacobian(Q, frame, reference) -> (N, 6, nv)``
    rows ``(v; w)``, Pinocchio's meaning of ``reference`` (docs/jacobians.md):
    ``local_world_aligned`` is the velocity of the frame's origin and its
    angular velocity in root axes; ``local`` the same in the frame's axes;
    ``world`` the spatial velocity at the root origin.

An output of the wrong shape, a non-finite number, or a pose that is not a
rigid transform is recorded against the system that returned it, and the
sweep goes on.

Optional: the library's own loops
---------------------------------
``native_loops(frames, end_effector) -> {(label, quantity): (prepare, loop)}``
    for the peers benchmark (``finite-screw bench --suites peers``): the
    library's inner loop without the adapter's conversions, beside the
    adapter's rows. ``quantity`` is ``"fk"`` or ``"jacobian"``;
    ``prepare(Q)`` converts canonical configurations once (untimed) and
    ``loop(P)`` is what is timed. :class:`Adapter` answers ``{}`` (no such row).

The built-in peers' modules hold every call the validation makes into their
library (the benchmarks' loops, second order, MJCF/SDF loading, corpus poses):
nothing outside ``validation/adapters/`` imports a peer.

:class:`Adapter` below is a convenience base class (the name mapping and
the checks); a duck-typed class with the same attributes works as well.
"""

from __future__ import annotations

import importlib
import xml.etree.ElementTree as ET

import numpy as np

from finite_screw.model import KINDS, REFERENCES

__all__ = [
    "REFERENCES",
    "Adapter",
    "Unsupported",
    "import_peer",
    "q_width",
    "v_width",
    "offsets",
    "urdf_mimic_joints",
    "urdf_kinematics_xml",
    "file_format",
    "short_reason",
]


class Unsupported(ValueError):
    """A model this system cannot represent: the harness records a skip with the message."""


def q_width(joint_type: str) -> int:
    """Width of one joint's slice of q (``finite_screw.model.KINDS``)."""
    return KINDS[joint_type].nq


def v_width(joint_type: str) -> int:
    """Width of one joint's slice of v."""
    return KINDS[joint_type].nv


def offsets(widths) -> list[int]:
    """Start index of each slice, for consecutive slices of the given widths."""
    return [int(x) for x in np.concatenate([[0], np.cumsum(widths)])[:-1]] if len(widths) else []


def import_peer(module: str, extra: str = "validation"):
    """Import a heavy peer lazily, telling the user which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"the validation harness needs {module!r}: "
                          f"pip install 'finite-screw[{extra}]'") from exc


def short_reason(exc: BaseException) -> str:
    """The first line of ``"Type: message"`` of an exception, at most 200 characters
    (how a report names a peer's failure)."""
    text = f"{type(exc).__name__}: {exc}".strip().splitlines()
    return text[0][:200] if text else type(exc).__name__


def file_format(path) -> str:
    """``"urdf"``, ``"mjcf"`` or ``"sdf"`` (finite-screw's own rule: root tag, then extension)."""
    from finite_screw.io import reader_for

    return reader_for(path)


def urdf_mimic_joints(urdf_path) -> dict[str, str]:
    """``{follower: leader}`` for every ``<joint><mimic joint=...>`` in a URDF.

    Read straight from the XML, independently of every system, so the harness
    can decide *before* loading whether a ``followed`` run is meaningful for a
    system that cannot follow mimic joints. Not a URDF (or not XML): ``{}``.
    """
    try:
        root = ET.parse(str(urdf_path)).getroot()
    except (ET.ParseError, OSError):
        return {}  # every system will report its own load failure
    if root.tag != "robot":
        return {}
    out = {}
    for joint in root.findall("joint"):  # not the <joint> of a <transmission>
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("type") != "fixed":
            out[joint.get("name")] = mimic.get("joint")
    return out


def urdf_kinematics_xml(urdf_path, *, mujoco: bool = False, strip_mimic: bool = False) -> str:
    """The URDF with only what kinematics needs (docs/peers.md).

    ``<visual>``, ``<collision>`` and ``<inertial>`` are removed (a simulator
    loads meshes and validates inertias even though poses need neither) and
    each link gets the same small placeholder inertia. ``mujoco=True`` adds
    ``<mujoco><compiler fusestatic="false"/></mujoco>``: without it MuJoCo's
    importer fuses fixed-joint links into their parents and their frames
    disappear. ``strip_mimic=True`` removes ``<mimic>`` (followers independent).
    """
    root = ET.parse(str(urdf_path)).getroot()
    if strip_mimic:
        for joint in root.findall("joint"):
            for element in joint.findall("mimic"):
                joint.remove(element)
    for link in root.findall("link"):
        for tag in ("visual", "collision", "inertial"):
            for element in link.findall(tag):
                link.remove(element)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(inertial, "mass", value="1")
        ET.SubElement(inertial, "inertia", ixx="1e-3", iyy="1e-3", izz="1e-3",
                      ixy="0", ixz="0", iyz="0")
    for element in root.findall("mujoco"):
        root.remove(element)
    if mujoco:
        block = ET.SubElement(root, "mujoco")
        ET.SubElement(block, "compiler", fusestatic="false", discardvisual="true",
                      balanceinertia="true", strippath="true")
    return ET.tostring(root, encoding="unicode")


class Adapter:
    """Convenience base class of the protocol (see the module docstring)."""

    name: str = "unnamed"
    tolerance_class: str = "float64"
    formats: tuple[str, ...] = ("urdf",)
    follows_mimic: bool = True
    extra: str = "validation"
    references: tuple[str, ...] = REFERENCES

    joint_names: list[str]
    joint_types: list[str]
    frame_names: list[str]

    @property
    def nq(self) -> int:
        return sum(q_width(t) for t in self.joint_types)

    @property
    def nv(self) -> int:
        return sum(v_width(t) for t in self.joint_types)

    def fk(self, Q: np.ndarray, frames: list[str]) -> np.ndarray:
        """``Q (N, nq)`` canonical -> ``(N, len(frames), 4, 4)`` float64."""
        raise NotImplementedError

    def jacobian(self, Q: np.ndarray, frame: str, reference: str) -> np.ndarray:
        """``Q (N, nq)`` canonical -> ``(N, 6, nv)``, rows ``(v; w)``."""
        raise NotImplementedError

    def native_loops(self, frames: list[str], end_effector: str) -> dict:
        """The library's own loops for the peers benchmark (module docstring); none here."""
        return {}

    # Helpers shared by the subclasses -------------------------------------

    def _adopt_order(self, native: dict[str, str], joint_names) -> None:
        """Take the canonical order (or the native one when none is given).

        ``native`` maps this system's joint names to their canonical kinds.
        The two sets must be equal: a missing or extra joint means the systems
        disagree on the model itself, and comparing numbers would be
        meaningless. Sets ``_q0`` / ``_v0``: name -> start of its slice.
        """
        if joint_names is None:
            joint_names = list(native)
        joint_names = list(joint_names)
        missing = [j for j in joint_names if j not in native]
        extra = [j for j in native if j not in set(joint_names)]
        if missing or extra:
            raise ValueError(
                f"{self.name}: its moving joints differ from the canonical ones "
                f"(not in {self.name}: {missing}; only in {self.name}: {extra})")
        self.joint_names = joint_names
        self.joint_types = [native[j] for j in joint_names]
        self._q0 = dict(zip(joint_names, offsets([q_width(t) for t in self.joint_types])))
        self._v0 = dict(zip(joint_names, offsets([v_width(t) for t in self.joint_types])))

    def _check_Q(self, Q) -> np.ndarray:
        Q = np.asarray(Q, dtype=np.float64)
        if Q.ndim != 2 or Q.shape[1] != self.nq:
            raise ValueError(f"{self.name}: Q must be (N, {self.nq}), got {Q.shape}")
        return Q

    def _check_reference(self, reference: str) -> None:
        if reference not in self.references:
            raise ValueError(f"{self.name} has no {reference!r} Jacobian (it has {self.references})")

    def _check_frames(self, frames) -> None:
        known = set(self.frame_names)
        unknown = [f for f in frames if f not in known]
        if unknown:
            raise KeyError(f"{self.name}: unknown frames {unknown}")


# ------------------------------------------------------------------ shared conversions
#
# The adapters keep their own rotation formulas instead of finite_screw.rotations,
# on purpose (as validation/references.py does): they turn finite-screw's q into each
# peer's, and a conversion shared with the library would let a rotation bug in it
# agree with itself.


def skew(p: np.ndarray) -> np.ndarray:
    """``(..., 3)`` -> ``(..., 3, 3)`` with ``skew(p) @ x = p x x``."""
    out = np.zeros(p.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -p[..., 2], p[..., 1]
    out[..., 1, 0], out[..., 1, 2] = p[..., 2], -p[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -p[..., 1], p[..., 0]
    return out


def from_local_world_aligned(J_lwa: np.ndarray, T: np.ndarray, reference: str) -> np.ndarray:
    """A ``(6, nv)`` ``local_world_aligned`` Jacobian, re-expressed (docs/jacobians.md).

    ``T`` is the frame's pose in the root. ``local``: both halves rotated
    into the frame's axes, ``R^T``. ``world``: the velocity of the point at
    the root's origin, ``v_0 = v_p - w x p = v_p + p x w``.
    """
    if reference == "local_world_aligned":
        return J_lwa
    R, p = T[:3, :3], T[:3, 3]
    v, w = J_lwa[:3], J_lwa[3:]
    if reference == "local":
        return np.concatenate([R.T @ v, R.T @ w])
    if reference == "world":
        return np.concatenate([v + skew(p) @ w, w])
    raise ValueError(f"unknown reference {reference!r}; expected one of {REFERENCES}")


def from_local_world_aligned_batch(J_lwa: np.ndarray, T: np.ndarray, reference: str) -> np.ndarray:
    """:func:`from_local_world_aligned` for ``(N, 6, nv)`` and ``(N, 4, 4)``."""
    if reference == "local_world_aligned":
        return J_lwa.copy()
    R, p = T[:, :3, :3], T[:, :3, 3]
    v, w = J_lwa[:, :3], J_lwa[:, 3:]
    Rt = np.swapaxes(R, -1, -2)
    if reference == "local":
        return np.concatenate([Rt @ v, Rt @ w], axis=1)
    if reference == "world":
        return np.concatenate([v + skew(p) @ w, w], axis=1)
    raise ValueError(f"unknown reference {reference!r}; expected one of {REFERENCES}")


class LwaCache:
    """The last configurations' ``local_world_aligned`` Jacobians and poses, per frame.

    The harness asks for the three references of a frame one after the other on
    the same ``Q``; a peer that computes one (MuJoCo, Drake) derives the other
    two from it instead of recomputing.
    """

    def __init__(self):
        self._key, self._frames = None, {}

    def get(self, Q: np.ndarray, frame: str, compute):
        key = (Q.shape, Q.tobytes())
        if key != self._key:
            self._key, self._frames = key, {}
        if frame not in self._frames:
            self._frames[frame] = compute()
        return self._frames[frame]


class FromLocalWorldAligned:
    """A mixin for adapters whose native Jacobian is LOCAL_WORLD_ALIGNED (MuJoCo's
    ``mj_jacBody``, Drake's translational/rotational pair): they define
    ``_jacobian_lwa(Q, frame) -> (J (N, 6, nv), T (N, 4, 4))``, and the three
    references follow from it, one computation per batch and frame (``LwaCache``)."""

    def jacobian(self, Q, frame, reference):
        Q = self._check_Q(Q)
        self._check_reference(reference)
        self._check_frames([frame])
        if not hasattr(self, "_lwa"):
            self._lwa = LwaCache()
        J, T = self._lwa.get(Q, frame, lambda: self._jacobian_lwa(Q, frame))
        return from_local_world_aligned_batch(J, T, reference)


def quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[qx qy qz qw]`` (normalised here) -> 3x3."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """3x3 rotation -> ``[qw qx qy qz]`` (Shepperd's method, stable near half-turns)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    return np.asarray(q, float)


def urdf_joint_origins(urdf_path) -> dict[str, np.ndarray]:
    """``{joint name: 4x4 origin}`` from a URDF's ``<origin xyz rpy>`` (fixed-axis RPY)."""
    out = {}
    for joint in ET.parse(str(urdf_path)).getroot().findall("joint"):
        o = joint.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        r, p, y = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        T = np.eye(4)
        T[:3, :3] = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                              [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                              [-sp, cp * sr, cp * cr]])
        T[:3, 3] = xyz
        out[joint.get("name")] = T
    return out
