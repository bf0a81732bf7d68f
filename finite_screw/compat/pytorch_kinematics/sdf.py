"""``build_chain_from_sdf`` and ``build_serial_chain_from_sdf`` over finite-screw's
SDF reader (``finite_screw.io.sdf.parse_sdf``)."""

from __future__ import annotations

from .chain import Chain, SerialChain
from .urdf import _text

__all__ = ["build_chain_from_sdf", "build_serial_chain_from_sdf"]


def build_chain_from_sdf(data) -> Chain:
    """A :class:`Chain` from SDF text (the first model)."""
    from ...io.sdf import parse_sdf

    return Chain(parse_sdf(_text(data, "SDF")))


def build_serial_chain_from_sdf(data, end_link_name: str, root_link_name: str = "") -> SerialChain:
    """A :class:`SerialChain` from SDF text, ``root_link_name`` (default: the
    model's root link) to ``end_link_name``."""
    return SerialChain(build_chain_from_sdf(data), end_link_name, root_link_name or "")
