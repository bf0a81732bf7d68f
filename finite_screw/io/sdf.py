"""An SDF (SDFormat) reader: the kinematic tree of one model.

``parse_sdf(source, model=None)`` reads a ``<model>`` (directly below
``<sdf>``, or in a ``<world>``; ``model`` picks one by name when there are
several) into the model layer's :class:`~finite_screw.model.KinematicTree`,
on the hardened XML parser of ``finite_screw.io._xml``.

Frames (SDFormat 1.7+ semantics; docs/sdf.md has the rules by version):

- ``<pose relative_to="F">x y z roll pitch yaw</pose>`` (``degrees="true"``
  and ``rotation_format="quat_xyzw"`` with 7 values also read); the
  rotation is fixed-axis roll, pitch, yaw as in URDF;
- the default ``relative_to``: a link's, a nested model's and an
  ``attached_to``-less ``<frame>``'s is the enclosing model frame; a
  joint's is its child link; a ``<frame attached_to>``'s is that frame;
- names inside a nested model are scoped ``inner::name``; ``__model__`` is
  the enclosing model's frame; ``world`` is the world frame; a partially
  flattened name (``M1::L1``, a ``<frame name="M1::__model__">``) is an
  ordinary name of the enclosing scope;
- ``<axis><xyz>`` (default ``0 0 1``): SDFormat 1.4 in the parent model
  frame; 1.5-1.6 in the joint frame, or the model frame with
  ``<use_parent_model_frame>true``; 1.7+ in the joint frame unless
  ``expressed_in`` names another frame.

Leniency as libsdformat's, each case with an :class:`~finite_screw.errors.SDFWarning`
naming the file, element and line: an element newer than the declared version
(``relative_to`` or ``expressed_in`` before 1.7, ``screw_thread_pitch``
before 1.10) is read by the newest rules, as libsdformat upgrades every
file; a ``<velocity>`` or ``<effort>`` whose number is followed by stray
characters is read as the number. Numbers kinematics uses (poses, axes,
position limits, pitches) stay strict.

Joints: ``revolute`` (``<limit>`` lower/upper; limits at or beyond ``+-1e16``
(SDFormat's defaults, Gazebo's +-DBL_MAX) mean unlimited; ``<velocity>`` and
``<effort>``, whose default -1, as any negative value, means none),
``continuous``, ``prismatic``, ``fixed``, ``screw`` (the screw kind:
``<screw_thread_pitch>`` in m/rev, or the older ``<thread_pitch>`` in rad/m
with Gazebo-classic's sign, read as Drake reads them; docs/sdf.md),
``ball`` (the ball kind: ``q = [qx qy qz qw]`` turns the child about the
joint frame's origin, in the joint frame's axes; a hidden node
``<child>/<name>`` carries the joint frame when its axes are not the
child link's) and
``universal`` / ``revolute2`` (two revolute joints: ``<name>`` about
``<axis>``, then ``<name>::axis2`` about ``<axis2>``, with a hidden node
``<child>/<name>`` between them). Other types (``gearbox``) and
``<include>`` (model URIs need resolving) are refused.

The tree's root is ``world``; a link that no joint moves is welded to the
world at its pose (SDF would make it a free body: ``floating_base`` or a
joint to ``world`` says otherwise). Everything else (visuals, collisions,
inertials, sensors, plugins) is skipped.

Bad input raises :class:`~finite_screw.errors.SDFError` naming the file,
the element and its line; nothing half-built is returned.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import SDFError, SDFWarning
from ..model import Joint, KinematicTree
from ..rotations import matrix_from_quaternion, rpy_to_matrix
from . import _xml

__all__ = ["parse_sdf"]

_TYPES = ("revolute", "continuous", "prismatic", "fixed", "ball", "universal", "revolute2", "screw")
#: Limits at or beyond this magnitude mean none: SDFormat's default limits are
#: +-1e16, and Gazebo writes +-DBL_MAX (1.79769e+308) for "no limit".
_UNLIMITED = 1e16
_X = np.array([1.0, 0.0, 0.0])
_X.setflags(write=False)
_Z = np.array([0.0, 0.0, 1.0])  # SDFormat's default <xyz> (URDF's is 1 0 0)
_Z.setflags(write=False)
#: SDFormat's default screw_thread_pitch: 1 m per revolution, right-handed (libsdformat, Drake).
_DEFAULT_SCREW_THREAD_PITCH = 1.0


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


class _Reader:
    def __init__(self, label: str, version: tuple[int, int]):
        self.label = label
        self.version = version
        self.modern = version >= (1, 7)
        # frame name -> (element, relative_to name or None, X_relative_frame, kind)
        self.frames: dict[str, tuple] = {"world": (None, None, np.eye(4), "world")}
        self.attached: dict[str, str] = {}  # frame -> the frame it is attached to (to find a link)
        self.links: list[str] = []
        self.joints: list[tuple] = []  # (element, scope, scoped name)
        self.resolved: dict[str, np.ndarray] = {"world": np.eye(4)}

    def error(self, element, message) -> SDFError:
        return SDFError(f"{_xml.where(element, self.label)}: {message}")

    def warn(self, element, message) -> None:
        # Point the warning at the first caller outside this module (the message names the file's line).
        frame, level = sys._getframe(0), 1
        while frame is not None and frame.f_code.co_filename == __file__:
            frame, level = frame.f_back, level + 1
        warnings.warn(SDFWarning(f"{_xml.where(element, self.label)}: {message}"), stacklevel=level)

    def newer(self, element, what: str, since: tuple[int, int]) -> None:
        """libsdformat upgrades every file to its newest version, so an element
        newer than the declared version is read by the newest rules: said here."""
        if self.version < since:
            self.warn(element, f"{what} needs SDFormat {since[0]}.{since[1]} or later (the file declares "
                               f"{self.version[0]}.{self.version[1]}); read by the newest rules, as libsdformat does")

    def pose(self, element: ET.Element, scope: str, default_parent: str):
        """``(relative_to frame, X)`` of an element's ``<pose>``."""
        p = element.find("pose")
        if p is None:
            return default_parent, np.eye(4)
        rel = p.get("relative_to")
        if rel:
            self.newer(p, "relative_to", (1, 7))
        text = (p.text or "").strip() or "0 0 0 0 0 0"
        fmt = p.get("rotation_format", "euler_rpy")
        what = f"{_xml.where(p, self.label)}"
        T = np.eye(4)
        if fmt == "quat_xyzw":
            v = _xml.floats(text, 7, what, SDFError)
            q = v[3:]
            n = np.linalg.norm(q)
            if n < 1e-12:
                raise self.error(p, f"the quaternion of {text!r} is zero")
            T[:3, :3] = matrix_from_quaternion([q[3], q[0], q[1], q[2]])  # xyzw -> wxyz
        elif fmt == "euler_rpy":
            v = _xml.floats(text, 6, what, SDFError)
            angles = np.radians(v[3:]) if p.get("degrees") == "true" else v[3:]
            T[:3, :3] = rpy_to_matrix(*angles)
        else:
            raise self.error(p, f"unknown rotation_format {fmt!r}")
        T[:3, 3] = v[:3]
        return (self.scoped(scope, rel, p) if rel else default_parent), T

    def scoped(self, scope: str, name: str, element) -> str:
        if name == "world":
            return "world"
        if name == "__model__":
            return scope + "__model__"
        return scope + name

    def add_frame(self, element, name: str, rel: str, X: np.ndarray, kind: str):
        if name in self.frames:
            raise self.error(element, f"the name {name!r} is used twice")
        self.frames[name] = (element, rel, X, kind)

    def read_model(self, element: ET.Element, scope: str, parent_frame: str, outer: str = ""):
        """Collect the frames, links and joints of a model (recursively);
        its own pose is in the enclosing scope ``outer``."""
        name = element.get("name")
        if not name:
            raise self.error(element, "has no name")
        rel, X = self.pose(element, outer, parent_frame)
        me = scope + "__model__" if not scope or scope.endswith("::") else scope
        self.add_frame(element, me, rel, X, "model")
        for child in element:
            if child.tag == "include":
                raise self.error(child, "<include> is not supported (model URIs would need resolving)")
            if child.tag == "link":
                n = child.get("name")
                if not n:
                    raise self.error(child, "has no name")
                r, X = self.pose(child, scope, me)
                self.add_frame(child, scope + n, r, X, "link")
                self.links.append(scope + n)
            elif child.tag == "frame":
                n = child.get("name")
                if not n:
                    raise self.error(child, "has no name")
                att = child.get("attached_to")
                att = self.scoped(scope, att, child) if att else me
                r, X = self.pose(child, scope, att)
                self.add_frame(child, scope + n, r, X, "frame")
                self.attached[scope + n] = att
            elif child.tag == "model":
                inner = scope + child.get("name", "") + "::"
                self.read_model(child, inner, me, scope)
                # The nested model's own name is a frame of the outer scope.
                self.frames[scope + child.get("name")] = (child, inner + "__model__", np.eye(4), "alias")
            elif child.tag == "joint":
                self.joints.append((child, scope, me))

    def world_pose(self, name: str, element=None, stack=()) -> np.ndarray:
        if name in self.resolved:
            return self.resolved[name]
        if name not in self.frames:
            raise self.error(element, f"frame {name!r} is not defined") if element is not None else \
                SDFError(f"{self.label}: frame {name!r} is not defined")
        if name in stack:
            raise self.error(self.frames[name][0], f"poses form a cycle: {' -> '.join(stack + (name,))}")
        el, rel, X, _ = self.frames[name]
        T = self.world_pose(rel, el, stack + (name,)) @ X
        self.resolved[name] = T
        return T

    def link_of(self, name: str, element) -> str:
        seen = set()
        while name in self.frames and self.frames[name][3] in ("frame", "alias", "joint"):
            if name in seen:
                raise self.error(element, f"frame {name!r} is attached in a cycle")
            seen.add(name)
            name = self.attached.get(name) or self.frames[name][1]
        if name == "world" or (name in self.frames and self.frames[name][3] == "link"):
            return name
        if name.endswith("__model__"):
            raise self.error(element, f"{name!r} is a model frame, not a link")
        raise self.error(element, f"{name!r} is not a link or frame")

    def read_joints(self):
        # Joint frames first: their names can be relative_to targets.
        records = []
        for el, scope, me in self.joints:
            n = el.get("name")
            if not n:
                raise self.error(el, "has no name")
            jtype = el.get("type")
            if jtype not in _TYPES:
                raise self.error(el, f"unknown joint type {jtype!r} (expected one of {', '.join(_TYPES)})")
            names = {}
            for tag in ("parent", "child"):
                t = el.find(tag)
                if t is None or not (t.text or "").strip():
                    raise self.error(el, f"has no <{tag}>")
                names[tag] = self.scoped(scope, t.text.strip(), t)
            rel, X = self.pose(el, scope, names["child"])
            self.add_frame(el, scope + n, rel, X, "joint")
            self.attached[scope + n] = names["child"]
            records.append((el, scope, me, scope + n, jtype, names))
        return records

    def axis(self, el, tag: str, scope: str, me: str, joint_frame: str) -> tuple[np.ndarray, ET.Element]:
        """The world direction of a joint's ``<axis>`` (or ``<axis2>``), by the
        file's version (docs/sdf.md): 1.4 in the parent model frame; 1.5-1.6 in
        the joint frame unless ``use_parent_model_frame``; 1.7+ ``expressed_in``
        (default the joint frame). ``<xyz>`` defaults to ``0 0 1``."""
        a = el.find(tag)
        if a is None:
            raise self.error(el, f"a {el.get('type')} joint needs <{tag}>")
        xyz = a.find("xyz")
        if xyz is None:
            v, where_el = _Z, a
        else:
            v = _xml.floats((xyz.text or "").strip(), 3, _xml.where(xyz, self.label), SDFError)
            where_el = xyz
        n = np.linalg.norm(v)
        if n < 1e-12:
            raise self.error(xyz, f"the axis {xyz.text!r} is zero")
        upm = a.find("use_parent_model_frame")
        expressed = xyz.get("expressed_in") if xyz is not None else None
        if expressed:
            self.newer(xyz, "expressed_in", (1, 7))
            frame = self.scoped(scope, expressed, xyz)
        elif self.modern:
            if upm is not None:
                self.warn(upm, "use_parent_model_frame was removed in SDFormat 1.7 (use expressed_in); ignored, "
                               "as libsdformat does")
            frame = joint_frame
        elif upm is not None:
            self.newer(upm, "use_parent_model_frame", (1, 5))
            frame = me if (upm.text or "").strip() in ("true", "1") else joint_frame
        else:
            # 1.4: "the joint axis specified in the parent model frame" (its 1.5 converter adds
            # use_parent_model_frame=true); 1.5-1.6: the joint frame.
            frame = me if self.version < (1, 5) else joint_frame
        return self.world_pose(frame, where_el)[:3, :3] @ (v / n), a

    def limits(self, axis_el) -> tuple[float, float, float | None, float | None]:
        """``(lower, upper, velocity, effort)`` of an axis' ``<limit>``.

        Position limits at or beyond +-1e16 (DBL_MAX included) mean none; NaN
        and stray characters there are refused. Velocity and effort, which
        kinematics does not use, are read as libsdformat reads them: the
        leading number, with a warning when characters follow it."""
        lim = axis_el.find("limit")

        def element(tag):
            return lim.find(tag) if lim is not None else None

        def position(tag):
            e = element(tag)
            return None if e is None else _xml.number((e.text or "").strip(), _xml.where(e, self.label), SDFError,
                                                      allow_inf=True, limit=math.inf)

        def rate(tag):
            e = element(tag)
            if e is None:
                return None
            value, rest = _xml.lenient_number((e.text or "").strip(), _xml.where(e, self.label), SDFError)
            if rest:
                self.warn(e, f"{e.text.strip()!r}: read as {value!r}, ignoring {rest!r} (as libsdformat does)")
            return value if 0 <= value < math.inf else None  # SDFormat's -1 (any negative) means none

        lo, hi = position("lower"), position("upper")
        finite = lambda v: v is not None and abs(v) < _UNLIMITED  # noqa: E731
        return (lo if finite(lo) else -math.inf, hi if finite(hi) else math.inf, rate("velocity"), rate("effort"))

    def pitch(self, el) -> float:
        """A screw joint's translation per radian (m/rad; docs/sdf.md), as Drake
        reads it through libsdformat: ``<screw_thread_pitch>`` (1.10+, metres per
        revolution, right-handed) / 2 pi; else the older ``<thread_pitch>``
        (radians per metre, Gazebo-classic's sign: positive is left-handed) as
        -1 / thread_pitch; else the default 1 m/rev."""
        new, old = el.find("screw_thread_pitch"), el.find("thread_pitch")
        if new is not None:
            self.newer(new, "screw_thread_pitch", (1, 10))
            per_rev = _xml.number((new.text or "").strip(), _xml.where(new, self.label), SDFError)
            return per_rev / (2 * math.pi)
        if old is not None:
            rad_per_m = _xml.number((old.text or "").strip(), _xml.where(old, self.label), SDFError)
            if rad_per_m == 0:
                raise self.error(old, "a thread_pitch of 0 rad/m is an infinite translation per turn")
            return -1.0 / rad_per_m
        return _DEFAULT_SCREW_THREAD_PITCH / (2 * math.pi)


def _source(source):
    if isinstance(source, (str, bytes)):
        stripped = source.lstrip(b" \t\r\n\xef\xbb\xbf" if isinstance(source, bytes) else " \t\r\n\ufeff")
        if stripped[:1] in ("<", b"<"):
            return source, "<string>"
    elif not isinstance(source, os.PathLike):
        raise SDFError(f"expected an SDF path or SDF text, got {type(source).__name__}")
    path = os.fsdecode(source)
    if not os.path.isfile(path):
        raise SDFError(f"{path[:200]}: no such file (pass a path to an SDF file, or the SDF text starting with '<')")
    try:
        with open(path, "rb") as f:
            return f.read(), path
    except OSError as e:
        raise SDFError(f"{path[:200]}: cannot read: {e.strerror or e}") from None


def parse_sdf(source: str | bytes | os.PathLike, model: str | None = None) -> KinematicTree:
    """Read the kinematic tree of one SDF model (a path, or the SDF text).

    ``model`` names the model when the file holds several (below ``<sdf>``
    or in a ``<world>``); by default the only one.
    """
    data, label = _source(source)
    try:
        root, _ = _xml.parse(data, label)
    except ValueError as e:
        raise SDFError(f"{label}: {e}") from None
    if root.tag != "sdf":
        raise SDFError(f"{_xml.where(root, label)}: the root element must be <sdf>")
    try:
        version = tuple(int(x) for x in root.get("version", "1.9").split(".")[:2])
    except ValueError:
        raise SDFError(f"{_xml.where(root, label)}: version {root.get('version')!r} is not a number") from None
    models = [m for m in root if m.tag == "model"] + [m for w in root if w.tag == "world" for m in w if m.tag == "model"]
    if not models:
        raise SDFError(f"{_xml.where(root, label)}: has no <model>")
    names = [m.get("name") for m in models]
    if model is None:
        if len(models) > 1:
            raise SDFError(f"{label}: holds {len(models)} models ({', '.join(map(str, names))}); pass model=")
        element = models[0]
    elif model in names:
        element = models[names.index(model)]
    else:
        from ..errors import NotFoundError

        raise SDFError(f"{label}: {NotFoundError('model', model, [n for n in names if n])}")

    r = _Reader(label, version)
    r.read_model(element, "", "world")
    records = r.read_joints()
    if not r.links:
        raise SDFError(f"{_xml.where(element, label)}: has no <link>")

    # Joints as the tree's edges.
    parent_of: dict[str, tuple] = {}
    for rec in records:
        el, scope, me, jname, jtype, names = rec
        parent, child = r.link_of(names["parent"], el), r.link_of(names["child"], el)
        if child == "world":
            raise r.error(el, "the world cannot be a child")
        if child in parent_of:
            raise r.error(el, f"link {child!r} has two parent joints, {parent_of[child][3]!r} and {jname!r}")
        if parent == child:
            raise r.error(el, f"connects link {child!r} to itself")
        parent_of[child] = (*rec, parent)

    links, roles, joints = ["world"], {"world": "link"}, []
    T_link = {name: r.world_pose(name) for name in r.links}
    T_link["world"] = np.eye(4)

    def frozen(a):
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        return a

    done = {"world"}
    children: dict[str, list[str]] = {}
    for link in r.links:
        p = parent_of[link][-1] if link in parent_of else "world"
        children.setdefault(p, []).append(link)
    stack = list(reversed(children.get("world", [])))
    while stack:
        link = stack.pop()
        done.add(link)
        if link not in parent_of:
            links.append(link)
            joints.append(Joint(f"{link}:weld", "fixed", "world", link, frozen(T_link[link]), _X, -math.inf, math.inf,
                                None, None, None))
        else:
            el, scope, me, jname, jtype, names, parent = parent_of[link]
            T_child, T_joint = T_link[link], r.world_pose(jname)
            origin = _inv(T_link[parent]) @ T_child
            point = (_inv(T_child) @ T_joint[:, 3])[:3]
            if jtype == "fixed":
                links.append(link)
                joints.append(Joint(jname, "fixed", parent, link, frozen(origin), _X, -math.inf, math.inf, None, None,
                                    None))
            elif jtype == "ball" and np.allclose(T_joint[:3, :3], T_child[:3, :3], rtol=0, atol=1e-15):
                links.append(link)
                joints.append(Joint(jname, "ball", parent, link, frozen(origin), _X, -math.inf, math.inf, None, None,
                                    None, point=frozen(point)))
            elif jtype == "ball":
                # The quaternion turns in the joint frame's axes: a hidden node at the joint frame.
                node = f"{link}/{jname}"
                links += [node, link]
                roles[node] = "hidden"
                joints.append(Joint(jname, "ball", parent, node, frozen(_inv(T_link[parent]) @ T_joint), _X, -math.inf,
                                    math.inf, None, None, None))
                joints.append(Joint(f"{jname}:fixed", "fixed", node, link, frozen(_inv(T_joint) @ T_child), _X,
                                    -math.inf, math.inf, None, None, None))
            else:
                axes = ["axis"] + (["axis2"] if jtype in ("universal", "revolute2") else [])
                up, prev = parent, origin
                for k, tag in enumerate(axes):
                    a_world, a_el = r.axis(el, tag, scope, me, jname)
                    a_child = T_child[:3, :3].T @ a_world
                    lo, hi, velocity, effort = r.limits(a_el) \
                        if jtype in ("revolute", "prismatic", "revolute2", "universal", "screw") \
                        else (-math.inf, math.inf, None, None)
                    kind = jtype if jtype in ("prismatic", "screw") else ("revolute" if math.isfinite(lo) or
                                                                          math.isfinite(hi) else "continuous")
                    last = k == len(axes) - 1
                    node = link if last else f"{link}/{jname}"
                    name = jname if k == 0 else f"{jname}::axis2"
                    links.append(node)
                    if not last:
                        roles[node] = "hidden"
                    joints.append(Joint(name, kind, up, node, frozen(prev), frozen(a_child), lo, hi, velocity, effort,
                                        None, point=frozen(point), pitch=r.pitch(el) if kind == "screw" else 0.0))
                    up, prev = node, np.eye(4)
        stack.extend(reversed(children.get(link, [])))
    if len(done) - 1 < len(r.links):
        loop = next(link for link in r.links if link not in done)
        raise r.error(parent_of[loop][0], f"the joints form a cycle through link {loop!r}")
    return KinematicTree(name=element.get("name"), source=label, links=tuple(links), joints=tuple(joints),
                         root="world", roles=roles)
