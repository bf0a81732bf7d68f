"""MJCF ``<equality>`` and ``<actuator>``: the loops and the actuated joints of a MuJoCo model.

:func:`read_mjcf_closures` turns each active ``<equality>`` element into a
:class:`Closure` (the record lives here, in the readers' layer, so that
readers can make it; ``finite_screw.closures`` re-exports it) on the frames
of a Robot read from the same file (``Robot.from_file``: every body and site
is a frame, named as MuJoCo names it). :func:`read_mjcf_actuated` lists the joints that
``<actuator>`` elements drive (their ``joint=`` or ``jointinparent=``), in
file order: the joints an assembly holds by default.

MuJoCo's semantics (checked against mujoco 3.14 in tests/test_closures.py:
``efc_pos`` ~ 0 at our assembled q and ``efc_J`` spanning our rows):

- ``connect body1 body2 anchor``: ``anchor`` is a point of body1 (its
  frame); body2's point is where that point is in the configuration the
  model is defined in (qpos0, ``robot.neutral``). ``body2`` defaults to the
  world. ``connect site1 site2``: the two site origins coincide.
- ``weld body1 body2 [relpose] [anchor]``: ``anchor`` (default 0) is a point
  of body2. Without ``relpose`` (or with its quaternion all zero) body1's
  matching pose is body2's anchor frame at qpos0; with ``relpose = "x y z
  qw qx qy qz"`` body1's point is ``x y z`` (not moved by ``anchor``) and
  body2's orientation is body1's turned by the quaternion. ``weld site1
  site2``: the sites' frames coincide (MuJoCo refuses anchor or relpose there).
- ``joint joint1 [joint2] polycoef``: ``q1 - q1_0 = c0 + c1 (q2 - q2_0) + ...
  + c4 (q2 - q2_0)^4`` with ``q_0`` the joints' qpos0 (``joint2`` absent:
  ``q1 = q1_0 + c0``); ``polycoef`` defaults to ``0 1 0 0 0`` (1 to 5
  numbers, padded with zeros, as MuJoCo reads them). Its values apply to
  ``q`` in radians, whatever ``<compiler angle>`` says.
- ``active="false"`` elements are skipped (MuJoCo makes no rows for them).
  ``tendon``, ``flex`` and other kinds are refused.

Bad input (an unknown body, site or joint, a ``relpose`` that is not 7
finite numbers, a non-finite anchor) raises :class:`~finite_screw.errors.MJCFError`
naming the file, the element and its line.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import InvalidInputError, MJCFError, MJCFWarning
from ..rotations import matrix_from_quaternion
from . import _xml

__all__ = ["CLOSURE_KINDS", "JOINT_ROWS", "Closure", "read_mjcf_actuated", "read_mjcf_closures"]

#: Closure kinds and the rows each constrains (a ``joint`` closure: by its type, JOINT_ROWS).
#: Not ``finite_screw.model.KINDS``, the joint kinds.
CLOSURE_KINDS = {"point": 3, "pose": 6, "joint": None, "coupling": 1}

#: Rows of a loop joint (``kind="joint"``) by ``joint_type``: 6 minus its freedoms.
JOINT_ROWS = {"revolute": 5, "continuous": 5, "prismatic": 5, "universal": 4, "ball": 3, "fixed": 6}

_ONE_DOF = ("revolute", "continuous", "prismatic")


@dataclasses.dataclass(frozen=True, eq=False)
class Closure:
    """One loop-closing constraint between two frames of the spanning tree.

    ``offset_a``/``offset_b`` are the anchors' 4x4 poses in ``frame_a``'s and
    ``frame_b``'s axes (for a ``point`` only their translations matter).
    A ``joint`` closure is a loop joint of ``joint_type`` (JOINT_ROWS) whose
    axis is the anchors' z (a universal joint: anchor a's x and anchor b's y),
    the two anchors coinciding at the joint's zero (an SDF loop joint).
    A ``coupling`` names ``joints = (joint1,)`` or ``(joint1, joint2)``,
    with ``polycoef`` ``(c0..c4)`` and the reference values ``q_ref``.
    ``source`` says where it came from (``file:line``) for messages.
    """

    name: str
    kind: str
    frame_a: str | None = None
    frame_b: str | None = None
    offset_a: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    offset_b: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    joints: tuple[str, ...] = ()
    polycoef: tuple[float, ...] = ()
    q_ref: tuple[float, ...] = ()
    source: str = ""
    joint_type: str | None = None

    def __post_init__(self):
        if self.kind not in CLOSURE_KINDS:
            raise InvalidInputError(f"closure {self.name!r}: kind must be one of {sorted(CLOSURE_KINDS)}, "
                                    f"got {self.kind!r}")
        for key in ("offset_a", "offset_b"):
            T = np.array(getattr(self, key), dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise InvalidInputError(f"closure {self.name!r}: {key} must be a finite 4x4 pose")
            T.setflags(write=False)
            object.__setattr__(self, key, T)
        if self.kind == "coupling":
            if len(self.joints) not in (1, 2) or len(self.q_ref) != len(self.joints):
                raise InvalidInputError(f"closure {self.name!r}: a coupling names 1 or 2 joints with their q_ref")
            if len(self.polycoef) == 0 or not all(math.isfinite(c) for c in self.polycoef):
                raise InvalidInputError(f"closure {self.name!r}: polycoef must be finite numbers")
        elif self.kind == "joint" and self.joint_type not in JOINT_ROWS:
            raise InvalidInputError(f"closure {self.name!r}: joint_type must be one of {sorted(JOINT_ROWS)}, "
                                    f"got {self.joint_type!r}")
        if self.kind != "coupling" and (not self.frame_a or not self.frame_b):
            raise InvalidInputError(f"closure {self.name!r}: a {self.kind} closure names frame_a and frame_b")

    @property
    def rows(self) -> int:
        return JOINT_ROWS[self.joint_type] if self.kind == "joint" else CLOSURE_KINDS[self.kind]

    def __repr__(self) -> str:
        what = self.joints if self.kind == "coupling" else (self.frame_a, self.frame_b)
        return f"Closure({self.name!r}, {self.kind}, {what})"


def _load(source) -> tuple[ET.Element, str, str]:
    """The root of an MJCF (path or text) with its ``<include>`` files expanded."""
    if isinstance(source, (str, bytes)) and source.lstrip()[:1] in ("<", b"<"):
        data, label, folder = source, "<string>", os.getcwd()
    else:
        path = os.fsdecode(source)
        if not os.path.isfile(path):
            raise MJCFError(f"{path}: no such file (pass a path to an MJCF file, or the MJCF text)")
        with open(path, "rb") as f:
            data = f.read()
        label, folder = path, os.path.dirname(os.path.abspath(path))
    root = _parse(data, label)
    if root.tag != "mujoco":
        raise MJCFError(f"{_xml.where(root, label)}: the root element must be <mujoco>")
    _expand(root, folder, folder, (os.path.realpath(label),) if label != "<string>" else ())
    return root, label, folder


def _parse(data, label):
    try:
        root, _ = _xml.parse(data, label)
    except ValueError as e:
        raise MJCFError(f"{label}: {e}") from None
    return root


def _expand(element: ET.Element, main_dir: str, here: str, stack: tuple) -> None:
    """Replace ``<include file>`` by the file's children (looked up as MuJoCo does:
    the main file's folder, then the including file's)."""
    i = 0
    while i < len(element):
        child = element[i]
        if child.tag != "include":
            _expand(child, main_dir, here, stack)
            i += 1
            continue
        name = child.get("file") or ""
        candidates = [name] if os.path.isabs(name) else [os.path.join(main_dir, name), os.path.join(here, name)]
        path = next((p for p in candidates if name and os.path.isfile(p)), None)
        if path is None:
            raise MJCFError(f"{_xml.where(child)}: included file {name!r} not found")
        real = os.path.realpath(path)
        if real in stack:
            raise MJCFError(f"{_xml.where(child)}: include cycle through {os.path.basename(path)}")
        with open(path, "rb") as f:
            sub = _parse(f.read(), path)
        _expand(sub, main_dir, os.path.dirname(path), stack + (real,))
        element.remove(child)
        for k, grandchild in enumerate(list(sub)):
            element.insert(i + k, grandchild)
        i += len(sub)


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


class _Frames:
    """Name checks and qpos0 poses on the Robot's frames."""

    def __init__(self, robot):
        self.robot = robot
        self.roles = dict(zip(robot.frame_names, robot.frame_roles))
        self._T0 = {}

    def body(self, element, key) -> str:
        name = element.get(key)
        if self.roles.get(name) != "body":
            bodies = [n for n, r in self.roles.items() if r == "body"]
            raise MJCFError(f"{_xml.where(element)}: {key}={name!r} names no body "
                            f"({len(bodies)} known{_close(name, bodies)})")
        return name

    def site(self, element, key) -> str:
        name = element.get(key)
        frame = name if self.roles.get(name) == "site" else f"{name}#site"
        if self.roles.get(frame) != "site":
            sites = [n for n, r in self.roles.items() if r == "site"]
            raise MJCFError(f"{_xml.where(element)}: {key}={name!r} names no site "
                            f"({len(sites)} known{_close(name, sites)})")
        return frame

    def T0(self, frame) -> np.ndarray:
        """The frame's world pose in the configuration the model is defined in (qpos0)."""
        if frame not in self._T0:
            self._T0[frame] = self.robot.forward_kinematics(self.robot.neutral, [frame])[0]
        return self._T0[frame]


def _close(name, known) -> str:
    import difflib

    close = difflib.get_close_matches(str(name), known, n=3, cutoff=0.4)
    return f"; closest: {', '.join(close)}" if close else ""


def _floats(element, key, n, default=None):
    text = element.get(key)
    if text is None:
        return None if default is None else np.array(default, dtype=np.float64)
    return _xml.floats(text, n, f"{_xml.where(element)} {key}", MJCFError)


def _pair(element, frames: _Frames, kind: str):
    """``(frame1, frame2, by_site)``: body1/body2 or site1/site2, not a mix."""
    has_body, has_site = element.get("body1") is not None, element.get("site1") is not None
    if has_body == has_site:
        raise MJCFError(f"{_xml.where(element)}: a {kind} names either body1 (and body2) or site1 and site2")
    if has_site:
        extra = [k for k in ("anchor", "relpose", "body2") if element.get(k) is not None]
        if extra:
            raise MJCFError(f"{_xml.where(element)}: a {kind} between sites takes no {', '.join(extra)} "
                            "(MuJoCo refuses the mix)")
        if element.get("site2") is None:
            raise MJCFError(f"{_xml.where(element)}: site1 needs site2")
        return frames.site(element, "site1"), frames.site(element, "site2"), True
    if element.get("site2") is not None:
        raise MJCFError(f"{_xml.where(element)}: body1 cannot go with site2")
    b2 = frames.body(element, "body2") if element.get("body2") is not None else frames.robot.frame_names[0]
    return frames.body(element, "body1"), b2, False


def _name(element, kind, counter) -> str:
    return element.get("name") or f"{kind}{counter}"


def _where(element) -> str:
    n = _xml.line(element)
    return f"{_xml.file_of(element, '<string>')}{f':{n}' if n else ''}"


def _closure(element, frames: _Frames, index: int) -> Closure | None:
    tag = element.tag
    name = _name(element, tag, index)
    src = _where(element)
    if tag == "connect":
        a, b, by_site = _pair(element, frames, "connect")
        if by_site:
            return Closure(name, "point", a, b, source=src)
        anchor = _floats(element, "anchor", 3)
        if anchor is None:
            raise MJCFError(f"{_xml.where(element)}: a body connect needs anchor=\"x y z\" (in body1's frame)")
        off_a = _translation(anchor)
        off_b = np.linalg.inv(frames.T0(b)) @ frames.T0(a) @ off_a
        return Closure(name, "point", a, b, off_a, _translation(off_b[:3, 3]), source=src)
    if tag == "weld":
        a, b, by_site = _pair(element, frames, "weld")
        if by_site:
            return Closure(name, "pose", a, b, source=src)
        anchor = _floats(element, "anchor", 3, (0.0, 0.0, 0.0))
        off_b = _translation(anchor)
        relpose = _floats(element, "relpose", 7)
        if relpose is None or not np.any(relpose[3:]):
            # MuJoCo: relpose from qpos0, body1's pose matching body2's anchor frame.
            off_a = np.linalg.inv(frames.T0(a)) @ frames.T0(b) @ off_b
        else:
            quat = relpose[3:]
            if np.linalg.norm(quat) < 1e-10:
                raise MJCFError(f"{_xml.where(element)} relpose: the quaternion part has zero length")
            off_a = np.eye(4)
            off_a[:3, :3] = matrix_from_quaternion(quat)  # MuJoCo writes w x y z
            off_a[:3, 3] = relpose[:3]  # MuJoCo: body1's point is relpose's position, not moved by anchor
        return Closure(name, "pose", a, b, off_a, off_b, source=src)
    if tag == "joint":
        j1 = element.get("joint1")
        if j1 is None:
            raise MJCFError(f"{_xml.where(element)}: a joint equality needs joint1")
        names = (j1,) if element.get("joint2") is None else (j1, element.get("joint2"))
        by_name = {j.name: j for j in frames.robot.joints}
        refs = []
        for key, n in zip(("joint1", "joint2"), names):
            j = by_name.get(n)
            if j is None:
                raise MJCFError(f"{_xml.where(element)}: {key}={n!r} names no joint "
                                f"({len(by_name)} known{_close(n, list(by_name))})")
            if j.type not in ("revolute", "continuous", "prismatic"):
                raise MJCFError(f"{_xml.where(element)}: {key}={n!r} is a {j.type} joint; a joint equality "
                                "relates hinge and slide joints")
            refs.append(float(frames.robot.neutral[j.q_index]))
        # MuJoCo takes 1 to 5 coefficients and pads with zeros.
        coef = np.zeros(5)
        given = _floats(element, "polycoef", (1, 2, 3, 4, 5), (0.0, 1.0, 0.0, 0.0, 0.0))
        coef[:len(given)] = given
        return Closure(name, "coupling", joints=names, polycoef=tuple(float(c) for c in coef),
                       q_ref=tuple(refs), source=src)
    # Tendon, flex and distance equalities constrain no frame pose or joint value
    # that a closure records: the tree loads, and the user is told.
    warnings.warn(f"{_xml.where(element)}: <equality><{tag}> is left out (closures record connect, weld "
                  "and joint)", MJCFWarning, stacklevel=3)
    return None


def read_mjcf_closures(source, robot) -> tuple[Closure, ...]:
    """The closures of an MJCF file's ``<equality>`` elements, on ``robot``'s frames.

    ``source``: the path (or text) ``robot`` was read from; ``robot``: that
    file's Robot (``Robot.from_file(path)``). Unnamed elements are named
    ``<tag><i>`` (``i`` counting every equality element in file order).
    """
    root, _, _ = _load(source)
    frames = _Frames(robot)
    out = []
    index = 0
    for eq in root.iter("equality"):
        for element in eq:
            if not isinstance(element.tag, str):
                continue
            if element.get("active", "true") == "false":
                index += 1
                continue
            closure = _closure(element, frames, index)
            if closure is not None:
                out.append(closure)
            index += 1
    return tuple(out)


def read_mjcf_actuated(source, robot=None) -> tuple[str, ...]:
    """The joints the ``<actuator>`` elements drive (``joint=``/``jointinparent=``),
    in file order, each once. With ``robot``, an unknown joint is an MJCFError."""
    root, _, _ = _load(source)
    known = None if robot is None else set(robot.joint_names)
    out = []
    for act in root.iter("actuator"):
        for element in act:
            if not isinstance(element.tag, str):
                continue
            name = element.get("joint") or element.get("jointinparent")
            if name is None:
                continue
            if known is not None and name not in known:
                raise MJCFError(f"{_xml.where(element)}: joint={name!r} names no moving joint"
                                f"{_close(name, sorted(known))}")
            if name not in out:
                out.append(name)
    return tuple(out)
