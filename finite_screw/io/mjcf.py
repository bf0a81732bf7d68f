"""An MJCF (MuJoCo XML) reader: the kinematic tree and nothing else.

``parse_mjcf`` turns an MJCF file into the model layer's
:class:`~finite_screw.model.KinematicTree`, on the standard library's XML
parser (hardened as in ``finite_screw.io._xml``: no DOCTYPE, no entities).
MuJoCo's own compiled model is the ground truth it is checked against
(``tests/test_mjcf.py``; ``python -m finite_screw.validation.corpus``).

What it reads (MuJoCo's semantics, checked against mujoco 3.14):

- ``<compiler angle eulerseq>`` (every ``<compiler>``; ``angle`` defaults to
  ``degree``: body/site/frame ``euler`` and ``axisangle``, and a hinge's
  ``ref``/``range``, are in degrees unless ``angle="radian"``; in
  ``eulerseq`` a lowercase letter turns about the rotated (intrinsic) axis,
  an uppercase one about the fixed (extrinsic) axis);
- ``<default>`` classes, nested (a class inherits its parent's values) and
  chosen by ``class`` or by the nearest ``childclass`` of an enclosing
  body or frame; an element's own orientation replaces its class's;
- ``<include file>``: the included file's children replace the element;
  the path is looked up as MuJoCo does -- first relative to the main file's
  folder, then relative to the including file's folder (text sources: the
  current folder); a cycle is refused;
- ``<worldbody>`` (every top-level tree below it), ``<body>`` with ``pos``
  and one of ``quat``, ``axisangle``, ``euler``, ``xyaxes``, ``zaxis``;
  ``<frame>`` (its pose composes onto its children's); ``<replicate count
  offset euler sep>`` (copy ``i`` is posed by the offset composed ``i``
  times; names get ``sep`` and the copy's index, zero-padded, innermost
  replicate first, as MuJoCo names them);
- joints ``hinge``, ``slide``, ``ball`` and ``free`` (``<joint type>`` or
  ``<freejoint>``) with ``pos``, ``axis``, ``ref``, ``range``/``limited``;
  several joints in one body apply in order, each in the body frame as the
  previous ones left it;
- ``<site>`` with ``pos``, an orientation or ``fromto``.

Everything else (geoms, meshes, inertials, actuators, tendons, equality
constraints, cameras, lights, physics options) is skipped: it never makes a
model fail. ``<composite>``, ``<flexcomp>`` and ``<attach>`` create bodies
this reader does not build, so they are refused rather than dropped.

The tree (docs/model.md). The root is MuJoCo's ``world`` body. Every body is
a frame of role ``"body"``, every site a fixed child frame of role
``"site"``. A body with ``k`` joints is ``k`` nodes: the first ``k - 1``
are hidden (role ``"hidden"``, named ``"<body>/<joint>"``), the last is the
body itself. Joint kinds: a limited hinge is ``revolute``, an unlimited one
``continuous``; a slide is ``prismatic``; ``ball`` is the ball kind, ``free``
the floating kind.

Coordinates, MuJoCo's qpos mapped onto ours:

- hinge/slide: ``q`` is MuJoCo's qpos; the body is at its written pose at
  ``q = ref`` (``Joint.ref``), and ``qpos0 = ref``;
- ball: ``q = [qx qy qz qw]`` (MuJoCo writes ``w x y z``); velocity the
  angular velocity in the body frame (as MuJoCo's);
- free (only on a child of the world, as MuJoCo requires; the joint's
  ``pos`` is ignored, as MuJoCo ignores it): ``q = [x y z qx qy qz qw]``,
  the body's pose in the world (MuJoCo writes ``x y z w x y z``); the
  written pose is ``Joint.neutral`` (MuJoCo's qpos0). Velocities are ours
  (Pinocchio's): linear then angular, both in the body frame -- MuJoCo's
  linear velocity is in the world frame, so ``J_ours[:, :3] = J_mujoco[:, :3] @ R``.

Names. Bodies, joints and sites keep their MJCF names. An unnamed body is
``"body<i>"``, an unnamed joint ``"joint<i>"``, an unnamed site
``"site<i>"``, with ``i`` MuJoCo's id for it (bodies depth-first from the
world = 0; joints and sites in body order, in file order within a body). A
site whose name is also a body's is the frame ``"<name>#site"``. The fixed
joint above a jointless body is ``"<body>:fixed"``, above a site
``"<site>:site"``. A generated name that is already taken gets ``"_"``
appended until it is free.

Anything that cannot become a tree raises :class:`~finite_screw.errors.MJCFError`
naming the file, the element and its line; nothing half-built is returned.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from ..errors import MJCFError
from .. import rotations
from ..model import Joint, KinematicTree
from . import _xml

__all__ = ["parse_mjcf", "site_frame_name"]

_ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")
_JOINT_TYPES = ("hinge", "slide", "ball", "free")
_REFUSED = ("composite", "flexcomp", "attach")
_FROMTO_TYPES = ("capsule", "cylinder", "box", "ellipsoid")
_EPS = 1e-12


def site_frame_name(tree: KinematicTree, site: str) -> str:
    """The frame of MJCF site ``site`` in a tree from :func:`parse_mjcf`."""
    return site if tree.roles.get(site) == "site" else f"{site}#site"


# ---------------------------------------------------------------------- reading files
# MJCF's orientations (quat, axisangle, euler, xyaxes, zaxis) are read in
# _Reader.rotation; every conversion is finite_screw.rotations'.


@dataclass
class _Settings:
    degrees: bool = True
    eulerseq: str = "xyz"
    autolimits: bool = True


@dataclass
class _Body:
    """One body after frames and replicates are resolved (MuJoCo's id order)."""

    name: str | None
    parent: int
    T: np.ndarray  # T_parent_body
    joints: list = field(default_factory=list)  # (element, attrs)
    sites: list = field(default_factory=list)  # (element, name, T_body_site)
    element: ET.Element | None = None


class _Reader:
    def __init__(self, label: str, main_dir: str):
        self.label = label
        self.main_dir = main_dir
        self.settings = _Settings()
        self.classes: dict[str, dict[str, dict]] = {}

    # ------------------------------------------------------------ messages

    def error(self, element: ET.Element | None, message: str) -> MJCFError:
        if element is None:
            return MJCFError(f"{self.label}: {message}")
        return MJCFError(f"{_xml.where(element, self.label)}: {message}")

    def floats(self, element, key, n, value=None):
        text = element.get(key) if value is None else value
        return _xml.floats(text, n, f"{_xml.where(element, self.label)} {key}", MJCFError)

    def number(self, element, key, value=None):
        text = element.get(key) if value is None else value
        return _xml.number(text, f"{_xml.where(element, self.label)} {key}", MJCFError)

    # ------------------------------------------------------------ includes

    def load(self, data, label: str) -> ET.Element:
        try:
            root, _ = _xml.parse(data, label)
        except ValueError as e:
            raise MJCFError(f"{label}: {e}") from None
        return root

    def expand_includes(self, element: ET.Element, here: str, stack: tuple) -> None:
        """Replace every ``<include>`` below ``element`` by its file's children, in place."""
        i = 0
        while i < len(element):
            child = element[i]
            if child.tag != "include":
                self.expand_includes(child, here, stack)
                i += 1
                continue
            name = child.get("file")
            if not name:
                raise self.error(child, 'has no file="..."')
            candidates = [name] if os.path.isabs(name) else [os.path.join(self.main_dir, name),
                                                              os.path.join(here, name)]
            path = next((p for p in candidates if os.path.isfile(p)), None)
            if path is None:
                raise self.error(child, f"included file {name!r} not found (looked in {', '.join(candidates)})")
            real = os.path.realpath(path)
            if real in stack:
                chain = " -> ".join(os.path.basename(s) for s in stack + (real,))
                raise self.error(child, f"include cycle: {chain}")
            try:
                with open(path, "rb") as f:
                    data = f.read()
            except OSError as e:
                raise self.error(child, f"cannot read {path}: {e.strerror or e}") from None
            sub = self.load(data, path)
            if sub.tag not in ("mujoco", "mujocoinclude"):  # MuJoCo accepts the old <mujocoinclude>
                raise MJCFError(f"{_xml.where(sub, path)}: an included file's root must be <mujoco>")
            self.expand_includes(sub, os.path.dirname(path), stack + (real,))
            element.remove(child)
            for k, grandchild in enumerate(list(sub)):
                element.insert(i + k, grandchild)
            i += len(sub)

    # ------------------------------------------------------------ compiler and defaults

    def read_compiler(self, root: ET.Element) -> None:
        for c in root.iter("compiler"):
            angle = c.get("angle")
            if angle is not None:
                if angle not in ("degree", "radian"):
                    raise self.error(c, f"angle must be 'degree' or 'radian', got {angle!r}")
                self.settings.degrees = angle == "degree"
            seq = c.get("eulerseq")
            if seq is not None:
                if len(seq) != 3 or any(ch not in "xyzXYZ" for ch in seq):
                    raise self.error(c, f"eulerseq must be three of xyzXYZ, got {seq!r}")
                self.settings.eulerseq = seq
            auto = c.get("autolimits")
            if auto is not None:
                self.settings.autolimits = auto == "true"

    def read_defaults(self, root: ET.Element) -> None:
        """The class table: class -> element tag -> attributes, nested classes
        inheriting their parent's values. Top-level ``<default>`` elements are
        (or merge into) class ``main``, the class of everything without one."""
        self.classes["main"] = {}

        def merge(into: dict, element: ET.Element) -> None:
            for child in element:
                if child.tag == "default":
                    continue
                own = _xml.attributes(child)
                base = into.get(child.tag, {})
                if any(k in own for k in _ORIENTATIONS + ("fromto",)):
                    base = {k: v for k, v in base.items() if k not in _ORIENTATIONS + ("fromto",)}
                into[child.tag] = {**base, **own}

        def walk(element: ET.Element, inherited: dict) -> None:
            name = element.get("class")
            if not name:
                raise self.error(element, "a nested <default> needs a class")
            if name in self.classes:
                raise self.error(element, f"class {name!r} is defined twice")
            mine = {tag: dict(attrs) for tag, attrs in inherited.items()}
            merge(mine, element)
            self.classes[name] = mine
            for child in element:
                if child.tag == "default":
                    walk(child, mine)

        for top in (d for d in root if d.tag == "default"):
            if top.get("class", "main") != "main":
                walk(top, self.classes["main"])
                continue
            merge(self.classes["main"], top)
            for child in top:
                if child.tag == "default":
                    walk(child, self.classes["main"])

    def resolved(self, element: ET.Element, childclass: str | None) -> dict:
        """The element's attributes over those of its class."""
        cls = element.get("class", childclass or "main")
        if cls not in self.classes:
            raise self.error(element, f"class {cls!r} is not defined")
        base = self.classes[cls].get(element.tag, {})
        own = _xml.attributes(element)
        if any(k in own for k in _ORIENTATIONS) or "fromto" in own:
            base = {k: v for k, v in base.items() if k not in _ORIENTATIONS + ("fromto",)}
        out = {**base, **own}
        out.pop("class", None)
        return out

    # ------------------------------------------------------------ poses

    def angle(self, value: float) -> float:
        return math.radians(value) if self.settings.degrees else value

    def rotation(self, element: ET.Element, attrs: dict) -> np.ndarray:
        given = [k for k in _ORIENTATIONS if k in attrs]
        if len(given) > 1:
            raise self.error(element, f"has more than one orientation: {', '.join(given)}")
        if not given:
            return np.eye(3)
        key = given[0]
        text = attrs[key]
        if key == "quat":
            q = self.floats(element, key, 4, text)
            n = np.linalg.norm(q)
            if n < _EPS:
                raise self.error(element, f"quat {text!r} is zero")
            return rotations.matrix_from_quaternion(q)
        if key == "axisangle":
            v = self.floats(element, key, 4, text)
            n = np.linalg.norm(v[:3])
            if n < _EPS:
                raise self.error(element, f"axisangle {text!r} has a zero axis")
            return rotations.rotation_about(v[:3] / n, self.angle(v[3]))
        if key == "euler":
            v = self.floats(element, key, 3, text)
            R = np.eye(3)
            for ch, a in zip(self.settings.eulerseq, v):
                Ri = rotations.rotation_about(np.eye(3)["xyz".index(ch.lower())], self.angle(a))
                R = R @ Ri if ch.islower() else Ri @ R
            return R
        if key == "xyaxes":
            v = self.floats(element, key, 6, text)
            x, y = v[:3], v[3:]
            nx = np.linalg.norm(x)
            if nx < _EPS:
                raise self.error(element, f"xyaxes {text!r}: the x axis is zero")
            x = x / nx
            y = y - x * (x @ y)
            ny = np.linalg.norm(y)
            if ny < _EPS:
                raise self.error(element, f"xyaxes {text!r} is degenerate (y is zero or parallel to x)")
            y = y / ny
            return np.column_stack([x, y, np.cross(x, y)])
        v = self.floats(element, key, 3, text)  # zaxis
        n = np.linalg.norm(v)
        if n < _EPS:
            raise self.error(element, f"zaxis {text!r} is zero")
        return rotations.frame_with_z(v)

    def pose(self, element: ET.Element, attrs: dict) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.rotation(element, attrs)
        if "pos" in attrs:
            T[:3, 3] = self.floats(element, "pos", 3, attrs["pos"])
        return T

    def site_pose(self, element: ET.Element, attrs: dict) -> np.ndarray:
        if "fromto" not in attrs:
            return self.pose(element, attrs)
        if "pos" in element.attrib or any(k in element.attrib for k in _ORIENTATIONS):
            raise self.error(element, "has both fromto and a pos or an orientation")
        if attrs.get("type", "sphere") not in _FROMTO_TYPES:
            raise self.error(element, f"fromto needs a site type of {', '.join(_FROMTO_TYPES)}")
        v = self.floats(element, "fromto", 6, attrs["fromto"])
        d = v[:3] - v[3:]  # MuJoCo's z axis points from 'to' to 'from'
        n = np.linalg.norm(d)
        T = np.eye(4)
        T[:3, 3] = (v[:3] + v[3:]) / 2
        if n >= _EPS:
            T[:3, :3] = rotations.frame_with_z(d)
        return T

    # ------------------------------------------------------------ replicate

    def expand_replicates(self, element: ET.Element) -> None:
        """Turn every ``<replicate>`` into ``count`` frames, innermost first."""
        for child in list(element):
            self.expand_replicates(child)
        i = 0
        while i < len(element):
            child = element[i]
            if child.tag != "replicate":
                i += 1
                continue
            try:
                count = int(child.get("count", ""))
            except ValueError:
                raise self.error(child, f"count must be a positive integer, got {child.get('count')!r}") from None
            if count < 1:
                raise self.error(child, f"count must be a positive integer, got {count}")
            step = np.eye(4)
            if "offset" in child.attrib:
                step[:3, 3] = self.floats(child, "offset", 3)
            if "euler" in child.attrib:
                step[:3, :3] = self.rotation(child, {"euler": child.get("euler")})
            sep = child.get("sep", "")
            digits = len(str(count - 1))
            frames = []
            T = np.eye(4)
            for k in range(count):
                frame = ET.Element("frame", {_xml._LINE: _xml.line(child), _xml._FILE: _xml.file_of(child, self.label),
                                             "_T": T.copy()})
                for grandchild in child:
                    copy = _xml.copy_tree(grandchild)
                    suffix = f"{sep}{k:0{digits}d}"
                    for e in copy.iter():
                        if e.get("name"):
                            e.set("name", e.get("name") + suffix)
                    frame.append(copy)
                frames.append(frame)
                T = T @ step
            element.remove(child)
            for k, frame in enumerate(frames):
                element.insert(i + k, frame)
            i += len(frames)

    # ------------------------------------------------------------ bodies

    def collect(self, worldbodies: list[ET.Element]) -> list[_Body]:
        """Bodies in MuJoCo's id order (depth-first), frames folded into poses."""
        bodies = [_Body("world", -1, np.eye(4), element=worldbodies[0] if worldbodies else None)]

        def visit(container: ET.Element, owner: int, T_owner: np.ndarray, childclass: str | None):
            for child in container:
                tag = child.tag
                if tag in _REFUSED:
                    raise self.error(child, f"<{tag}> is not supported (it creates bodies this reader does not build)")
                if tag == "frame":
                    if "_T" in child.attrib:  # a replicate copy
                        T = child.attrib["_T"]
                    else:
                        T = self.pose(child, _xml.attributes(child))  # frames take nothing from classes
                    cc = child.get("childclass", childclass)
                    self.check_class(child, cc)
                    visit(child, owner, T_owner @ T, cc)
                elif tag == "body":
                    cc = child.get("childclass", childclass)
                    self.check_class(child, cc)
                    T = T_owner @ self.pose(child, _xml.attributes(child))
                    b = _Body(child.get("name"), owner, T, element=child)
                    bodies.append(b)
                    index = len(bodies) - 1
                    for e in child:
                        if e.tag in ("joint", "freejoint"):
                            attrs = self.resolved(e, cc) if e.tag == "joint" else {"type": "free",
                                                                                 **_xml.attributes(e)}
                            b.joints.append((e, attrs))
                    visit(child, index, np.eye(4), cc)
                elif tag == "site":
                    attrs = self.resolved(child, childclass)
                    bodies[owner].sites.append((child, child.get("name"), T_owner @ self.site_pose(child, attrs)))
                elif tag in ("joint", "freejoint") and owner == 0:
                    raise self.error(child, "the world body cannot have joints")

        for wb in worldbodies:
            visit(wb, 0, np.eye(4), None)
        return bodies

    def check_class(self, element, cls):
        if cls is not None and cls not in self.classes:
            raise self.error(element, f"class {cls!r} is not defined")

    # ------------------------------------------------------------ the tree

    def joint_record(self, element, attrs, name, parent, child, origin) -> Joint:
        jtype = attrs.get("type", "hinge")
        if jtype not in _JOINT_TYPES:
            raise self.error(element, f"unknown joint type {jtype!r} (expected one of {', '.join(_JOINT_TYPES)})")
        point = self.floats(element, "pos", 3, attrs["pos"]) if "pos" in attrs else np.zeros(3)
        axis = np.array([0.0, 0.0, 1.0])
        if jtype in ("hinge", "slide"):
            if "axis" in attrs:
                axis = self.floats(element, "axis", 3, attrs["axis"])
            n = np.linalg.norm(axis)
            if n < _EPS:
                raise self.error(element, f"a {jtype} joint needs a non-zero axis, got {attrs.get('axis')!r}")
            axis = axis / n
        scale = self.angle if jtype == "hinge" else (lambda v: v)
        ref = scale(self.number(element, "ref", attrs["ref"])) if "ref" in attrs and jtype in ("hinge", "slide") else 0.0
        limited = attrs.get("limited", "auto")
        if limited not in ("true", "false", "auto"):
            raise self.error(element, f"limited must be true, false or auto, got {limited!r}")
        has_range = "range" in attrs
        if limited == "auto":
            limited = "true" if (has_range and self.settings.autolimits) else "false"
        lower, upper = -math.inf, math.inf
        if jtype in ("hinge", "slide") and limited == "true" and has_range:
            lo, hi = self.floats(element, "range", 2, attrs["range"])
            lower, upper = scale(lo), scale(hi)
        kind = {"hinge": "revolute" if math.isfinite(lower) else "continuous", "slide": "prismatic",
                "ball": "ball", "free": "floating"}[jtype]
        neutral = None
        if jtype == "free":
            T = origin  # the body's world pose (only a world child may be free)
            w, x, y, z = rotations.quaternion_from_matrix(T[:3, :3])
            neutral = (*T[:3, 3], x, y, z, w)
            origin = np.eye(4)
            point = np.zeros(3)
        origin = np.array(origin, dtype=float)
        for a in (origin, axis, point):
            a.setflags(write=False)
        return Joint(name, kind, parent, child, origin, axis, lower, upper, None, None, None,
                     point=point, ref=ref, neutral=neutral)

    def build(self, bodies: list[_Body], model_name: str) -> KinematicTree:
        taken: set[str] = set()

        def fresh(name: str) -> str:
            while name in taken:
                name += "_"
            taken.add(name)
            return name

        body_names = []
        # Named first, so that a generated name never takes a file's name.
        for b in bodies:
            if b.name:
                if b.name in taken:
                    raise self.error(b.element, f"body name {b.name!r} is used twice")
                taken.add(b.name)
        for i, b in enumerate(bodies):
            body_names.append(b.name if b.name else fresh(f"body{i}"))

        joint_names, site_names = {}, {}
        file_joints = [(bi, k, e, a) for bi, b in enumerate(bodies) for k, (e, a) in enumerate(b.joints)]
        file_sites = [(bi, k, e, n) for bi, b in enumerate(bodies) for k, (e, n, _) in enumerate(b.sites)]
        jt: set[str] = set()
        for bi, k, e, _ in file_joints:
            n = e.get("name")
            if n:
                if n in jt:
                    raise self.error(e, f"joint name {n!r} is used twice")
                jt.add(n)
        st: set[str] = set()
        for bi, k, e, n in file_sites:
            if n:
                if n in st:
                    raise self.error(e, f"site name {n!r} is used twice")
                st.add(n)
        for j, (bi, k, e, _) in enumerate(file_joints):
            n = e.get("name")
            if not n:
                n = f"joint{j}"
                while n in jt:
                    n += "_"
                jt.add(n)
            joint_names[bi, k] = n
        for s, (bi, k, e, n) in enumerate(file_sites):
            if not n:
                n = f"site{s}"
                while n in st or n in taken:
                    n += "_"
                st.add(n)
            site_names[bi, k] = fresh(n if n not in taken else f"{n}#site")

        links = ["world"]
        roles = {"world": "body"}
        joints: list[Joint] = []
        used_joint_names = set(jt)

        def fixed_name(base: str) -> str:
            while base in used_joint_names:
                base += "_"
            used_joint_names.add(base)
            return base

        def add_sites(bi: int, link: str):
            for k, (e, _, T) in enumerate(bodies[bi].sites):
                name = site_names[bi, k]
                links.append(name)
                roles[name] = "site"
                T = np.array(T)
                T.setflags(write=False)
                joints.append(Joint(fixed_name(f"{name}:site"), "fixed", link, name, T, _X, -math.inf, math.inf,
                                    None, None, None))

        add_sites(0, "world")
        children: dict[int, list[int]] = {}
        for i, b in enumerate(bodies[1:], start=1):
            children.setdefault(b.parent, []).append(i)

        stack = list(reversed(children.get(0, [])))
        while stack:
            bi = stack.pop()
            b = bodies[bi]
            name = body_names[bi]
            parent = body_names[b.parent]
            if not b.joints:
                links.append(name)
                roles[name] = "body"
                T = np.array(b.T)
                T.setflags(write=False)
                joints.append(Joint(fixed_name(f"{name}:fixed"), "fixed", parent, name, T, _X, -math.inf,
                                    math.inf, None, None, None))
            else:
                types = [a.get("type", "hinge") for _, a in b.joints]
                if "free" in types:
                    e = b.joints[types.index("free")][0]
                    if b.parent != 0:
                        raise self.error(e, "a free joint can only be used on a child of the world body")
                    if len(types) > 1:
                        raise self.error(e, "a free joint must be its body's only joint")
                origin = b.T
                for k, (e, attrs) in enumerate(b.joints):
                    jname = joint_names[bi, k]
                    last = k == len(b.joints) - 1
                    child = name if last else fresh(f"{name}/{jname}")
                    links.append(child)
                    roles[child] = "body" if last else "hidden"
                    joints.append(self.joint_record(e, attrs, jname, parent, child, origin))
                    parent, origin = child, np.eye(4)
            add_sites(bi, name)
            stack.extend(reversed(children.get(bi, [])))

        return KinematicTree(name=model_name, source=self.label, links=tuple(links), joints=tuple(joints),
                             root="world", roles=roles)


_X = np.array([1.0, 0.0, 0.0])
_X.setflags(write=False)


def _source(source) -> tuple[bytes, str, str]:
    """``(data, label, folder)`` of a path or of MJCF text."""
    if isinstance(source, (str, bytes)):
        stripped = source.lstrip(b" \t\r\n\xef\xbb\xbf" if isinstance(source, bytes) else " \t\r\n\ufeff")
        if stripped[:1] in ("<", b"<"):
            return (source.encode("utf-8") if isinstance(source, str) else source), "<string>", os.getcwd()
    elif not isinstance(source, os.PathLike):
        raise MJCFError(f"expected an MJCF path or MJCF text, got {type(source).__name__}")
    path = os.fsdecode(source)
    shown = path if len(path) <= 200 else path[:200] + "..."
    if not os.path.isfile(path):
        raise MJCFError(f"{shown}: no such file (pass a path to an MJCF file, or the MJCF text starting with '<')")
    try:
        with open(path, "rb") as f:
            return f.read(), path, os.path.dirname(os.path.abspath(path))
    except OSError as e:
        raise MJCFError(f"{shown}: cannot read: {e.strerror or e}") from None


def parse_mjcf(source: str | bytes | os.PathLike) -> KinematicTree:
    """Read the kinematic tree of an MJCF model (a path, or the XML text).

    See the module docstring for what is read, the joint coordinates and the
    names given to unnamed elements.
    """
    data, label, folder = _source(source)
    reader = _Reader(label, folder)
    root = reader.load(data, label)
    if root.tag != "mujoco":
        raise MJCFError(f"{_xml.where(root, label)}: the root element must be <mujoco>")
    start = (os.path.realpath(label),) if label != "<string>" else ()
    reader.expand_includes(root, folder, start)
    reader.read_compiler(root)
    reader.read_defaults(root)
    worldbodies = [e for e in root if e.tag == "worldbody"]
    for wb in worldbodies:
        reader.expand_replicates(wb)
    bodies = reader.collect(worldbodies)
    return reader.build(bodies, root.get("model") or "MuJoCo Model")
