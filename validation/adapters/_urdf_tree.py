"""What the new peers' adapters read from a URDF before handing it to their library.

Each peer of the scoreboard (docs/peers.md) maps joints and frames by name; this
module reads, independently of every library, which joints move, their kinds in
finite-screw's vocabulary (``finite_screw.model.KINDS``), the root link, and the
mimic followers, so an adapter can refuse (:class:`~.base.Unsupported`) what its
library cannot represent before the library fails on it in its own way.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from .base import Unsupported, file_format, urdf_kinematics_xml, urdf_mimic_joints

__all__ = ["UrdfTree", "read_tree", "kinematics_file"]


@dataclass
class UrdfTree:
    """The kinematic skeleton of a URDF: ``joints`` name -> (type, parent, child),
    ``links`` in file order, ``roots`` (links that are nobody's child), ``followers``
    ``{follower: leader}``."""

    joints: dict = field(default_factory=dict)
    links: list = field(default_factory=list)
    roots: list = field(default_factory=list)
    followers: dict = field(default_factory=dict)

    @property
    def root(self) -> str:
        return self.roots[0]

    def moving(self, *, mimic: bool) -> dict[str, str]:
        """``{joint: canonical kind}`` of the joints that have a coordinate: every
        non-fixed joint, less the mimic followers when they follow."""
        out = {}
        for name, (kind, _, _) in self.joints.items():
            if kind == "fixed" or (mimic and name in self.followers):
                continue
            out[name] = kind
        return out


def read_tree(path, system: str, *, kinds=("revolute", "continuous", "prismatic"),
              refuse_mimic: bool = False) -> UrdfTree:
    """Read ``path`` (a URDF) for ``system``; :class:`Unsupported` for another format,
    several roots, a moving joint whose kind is not in ``kinds``, or, with
    ``refuse_mimic`` (a library that ignores ``<mimic>``, asked to follow it), followers."""
    fmt = file_format(path)
    if fmt != "urdf":
        raise Unsupported(f"{system} reads URDF only, not {fmt}")
    root = ET.parse(str(path)).getroot()
    tree = UrdfTree()
    tree.links = [link.get("name") for link in root.findall("link")]
    children = set()
    for joint in root.findall("joint"):
        kind = joint.get("type")
        parent, child = joint.find("parent"), joint.find("child")
        p = parent.get("link") if parent is not None else None
        c = child.get("link") if child is not None else None
        tree.joints[joint.get("name")] = (kind, p, c)
        children.add(c)
        if kind not in ("fixed",) + tuple(kinds):
            raise Unsupported(f"{system} has no {kind!r} joint ({joint.get('name')!r})")
    tree.roots = [name for name in tree.links if name not in children]
    if len(tree.roots) != 1:
        raise Unsupported(f"{system} needs one root link, this URDF has {tree.roots}")
    tree.followers = urdf_mimic_joints(path)
    if refuse_mimic and tree.followers:
        raise Unsupported(f"{system} ignores <mimic> ({len(tree.followers)} followers would be independent joints)")
    return tree


def kinematics_file(path, *, strip_mimic: bool = False) -> str:
    """The URDF with only what kinematics needs (``base.urdf_kinematics_xml``) written to a
    temporary file, for the libraries that read only a path; returns the path (the caller
    removes it)."""
    fd, name = tempfile.mkstemp(suffix=".urdf", prefix="fs_peer_")
    with os.fdopen(fd, "w") as f:
        f.write(urdf_kinematics_xml(path, strip_mimic=strip_mimic))
    return name
