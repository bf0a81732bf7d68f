"""``build_chain_from_mjcf`` and ``build_serial_chain_from_mjcf`` over finite-screw's
MJCF reader (``finite_screw.io.mjcf.parse_mjcf``; MuJoCo itself is not needed).

Frames are the bodies and sites (pytorch-kinematics' frames); a body with
several joints is one frame whose joints are consecutive parameters (a
"composite joint", which pytorch-kinematics refuses).
"""

from __future__ import annotations

from ...errors import InvalidInputError
from .chain import Chain, SerialChain
from .urdf import _text

__all__ = ["build_chain_from_mjcf", "build_serial_chain_from_mjcf"]


def build_chain_from_mjcf(data, body=None, assets=None) -> Chain:
    """A :class:`Chain` from MJCF text. ``body`` (a body name) roots the chain
    at that body, as pytorch-kinematics; ``assets`` (MuJoCo's included
    files) is not supported: InvalidInputError."""
    from ...io.mjcf import parse_mjcf

    if assets:
        raise InvalidInputError("assets: included files are not supported by the drop-in's MJCF builder")
    chain = Chain(parse_mjcf(_text(data, "MJCF")))
    if body is None or body == 0:
        return chain
    if not isinstance(body, str):
        raise InvalidInputError(f"body: expected a body name, got {body!r}")
    return _subtree(chain, body)


def _subtree(chain: Chain, body: str) -> Chain:
    """The chain of the subtree below ``body`` (its root)."""
    from ...model import KinematicTree

    tree = chain._tree
    if body not in tree.links:
        from ...errors import FrameNotFoundError

        raise FrameNotFoundError(body, tree.links)
    links, joints, todo = [body], [], [body]
    while todo:
        for j in tree.child_joints(todo.pop(0)):
            links.append(j.child)
            joints.append(j)
            todo.append(j.child)
    sub = KinematicTree(name=tree.name, source=tree.source, links=tuple(links), joints=tuple(joints), root=body,
                        roles={link: tree.role(link) for link in links})
    return Chain(sub, dtype=chain.dtype, device=chain.device, mimic=chain.mimic)


def build_serial_chain_from_mjcf(data, end_link_name: str, root_link_name: str = "") -> SerialChain:
    """A :class:`SerialChain` from MJCF text, ``root_link_name`` (default: the
    world body) to ``end_link_name``."""
    return SerialChain(build_chain_from_mjcf(data), end_link_name, root_link_name or "")
