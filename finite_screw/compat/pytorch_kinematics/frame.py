"""pytorch-kinematics' ``Frame``, ``Link``, ``Joint`` and ``Visual``: the tree a
``Chain`` exposes (``chain.find_frame``, ``get_joints``, ``print_tree``).

They describe the file; the chain computes with finite screws, not with
these objects. ``Joint.joint_type`` is pytorch-kinematics' (``continuous``
reads as ``revolute``); joints pytorch-kinematics cannot load keep
finite-screw's kind name (``floating``, ``planar``, ``ball``). Limits are
float64 Python floats, exactly as the file states them.
"""

from __future__ import annotations

import torch

from ...errors import InvalidInputError

__all__ = ["Frame", "Joint", "Link", "Visual"]


class Visual:
    TYPES = ["box", "cylinder", "sphere", "capsule", "mesh"]

    def __init__(self, offset=None, geom_type=None, geom_param=None):
        self.offset, self.geom_type, self.geom_param = offset, geom_type, geom_param

    def __repr__(self) -> str:
        return f"Visual(offset={self.offset}, geom_type='{self.geom_type}', geom_param={self.geom_param})"


class Link:
    def __init__(self, name=None, offset=None, visuals=()):
        self.name, self.offset, self.visuals = name, offset, visuals

    def to(self, *args, **kwargs) -> "Link":
        if self.offset is not None:
            self.offset = self.offset.to(*args, **kwargs)
        return self

    def __repr__(self) -> str:
        return f"Link(name='{self.name}', offset={self.offset}, visuals={self.visuals})"


class Joint:
    """A joint: ``name``, ``offset`` (``Transform3d`` parent -> joint frame at
    zero), ``joint_type``, unit ``axis`` (joint frame), ``limits``,
    ``velocity_limits``, ``effort_limits`` (``(low, high)`` or None)."""

    TYPES = ["fixed", "revolute", "prismatic", "floating", "planar", "ball"]

    def __init__(self, name=None, offset=None, joint_type="fixed", axis=(0.0, 0.0, 1.0), dtype=torch.float32,
                 device="cpu", limits=None, velocity_limits=None, effort_limits=None):
        if joint_type not in self.TYPES:
            raise InvalidInputError(f"joint_type: expected one of {self.TYPES}, got {joint_type!r}")
        self.name, self.offset, self.joint_type = name, offset, joint_type
        axis = (0.0, 0.0, 1.0) if axis is None else axis
        axis = axis.detach().clone().to(dtype=dtype, device=device) if torch.is_tensor(axis) else \
            torch.tensor(axis, dtype=dtype, device=device)
        self.axis = axis / axis.norm()
        self.limits, self.velocity_limits, self.effort_limits = limits, velocity_limits, effort_limits

    def to(self, *args, **kwargs) -> "Joint":
        self.axis = self.axis.to(*args, **kwargs)
        if self.offset is not None:
            self.offset = self.offset.to(*args, **kwargs)
        return self

    def clamp(self, joint_position):
        return joint_position if self.limits is None else torch.clamp(joint_position, *self.limits)

    def __repr__(self) -> str:
        return f"Joint(name='{self.name}', offset={self.offset}, joint_type='{self.joint_type}', axis={self.axis})"


# print_tree's drawing, pytorch-kinematics' characters.
_SPACE, _BRANCH, _TEE, _LAST = "    ", "│   ", "├── ", "└── "


class Frame:
    def __init__(self, name=None, link=None, joint=None, children=None):
        self.name = "None" if name is None else name
        self.link = link if link is not None else Link()
        self.joint = joint if joint is not None else Joint()
        self.children = [] if children is None else list(children)

    def __str__(self, prefix: str = "", root: bool = True) -> str:
        out = prefix + self.name + "\n" if root else ""
        pointers = [_TEE] * (len(self.children) - 1) + [_LAST]
        for pointer, child in zip(pointers, self.children):
            out += prefix + pointer + child.name + "\n"
            if child.children:
                out += child.__str__(prefix + (_BRANCH if pointer == _TEE else _SPACE), root=False)
        return out

    def to(self, *args, **kwargs) -> "Frame":
        self.joint = self.joint.to(*args, **kwargs)
        self.link = self.link.to(*args, **kwargs)
        self.children = [c.to(*args, **kwargs) for c in self.children]
        return self

    def add_child(self, child: "Frame") -> None:
        self.children.append(child)

    def is_end(self) -> bool:
        return len(self.children) == 0

    def __repr__(self) -> str:
        return f"Frame(name='{self.name}', joint={self.joint.name!r}, children={[c.name for c in self.children]})"
