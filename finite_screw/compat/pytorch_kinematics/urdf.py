"""``build_chain_from_urdf`` and ``build_serial_chain_from_urdf`` over finite-screw's URDF reader."""

from __future__ import annotations

from ...errors import InvalidInputError
from ...io.urdf import parse_urdf
from .chain import Chain, SerialChain

__all__ = ["JOINT_TYPE_MAP", "build_chain_from_urdf", "build_serial_chain_from_urdf"]

#: URDF joint types -> pytorch-kinematics' (``Joint.joint_type``).
JOINT_TYPE_MAP = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic", "fixed": "fixed"}


def _text(data, what: str):
    """``data`` checked to be XML text (str or bytes), not a path."""
    if not isinstance(data, (str, bytes, bytearray)):
        raise InvalidInputError(f"data: expected {what} text (str or bytes), got {type(data).__name__}")
    text = data.decode("utf-8") if isinstance(data, (bytes, bytearray)) else data
    if not text.lstrip().startswith("<"):
        raise InvalidInputError(f"data: expected {what} text (it does not start with '<'); "
                                "pass open(path, 'rb').read() for a file")
    return bytes(data) if isinstance(data, (bytes, bytearray)) else data


def build_chain_from_urdf(data, *, mimic: bool = False) -> Chain:
    """A :class:`Chain` from URDF text (``str`` or ``bytes``). ``mimic=True``
    follows mimic joints; the default treats them as independent, like
    pytorch-kinematics."""
    return Chain(parse_urdf(_text(data, "URDF")), mimic=mimic)


def build_serial_chain_from_urdf(data, end_link_name: str, root_link_name: str = "", *,
                                 mimic: bool = False) -> SerialChain:
    """A :class:`SerialChain` from URDF text, from ``root_link_name`` (default:
    the URDF's root) to ``end_link_name``."""
    return SerialChain(build_chain_from_urdf(data, mimic=mimic), end_link_name, root_link_name or "")
