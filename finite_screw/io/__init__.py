"""Readers: file text -> :class:`~finite_screw.model.KinematicTree` -> :class:`~finite_screw.model.Model`.

One module per format, each on the standard library's XML parser, each
raising its own subclass of :class:`~finite_screw.errors.FileFormatError`
that names the file, the element and, where known, the line.
"""


import os

from ..errors import FileFormatError

__all__ = ["reader_for"]

_BY_EXTENSION = {".urdf": "urdf", ".xml": "mjcf", ".mjcf": "mjcf", ".sdf": "sdf", ".world": "sdf"}
_BY_ROOT_TAG = {"robot": "urdf", "mujoco": "mjcf", "sdf": "sdf"}


def reader_for(path: str | os.PathLike) -> str:
    """``"urdf"``, ``"mjcf"`` or ``"sdf"`` for a file: by its root tag when it
    can be read (an ``.xml`` may hold any of them), else by its extension."""
    import xml.etree.ElementTree as ET

    path = os.fspath(path)
    try:
        for _, element in ET.iterparse(path, events=("start",)):
            tag = element.tag.rsplit("}", 1)[-1]
            if tag in _BY_ROOT_TAG:
                return _BY_ROOT_TAG[tag]
            break
    except (OSError, ET.ParseError):
        pass
    ext = os.path.splitext(path)[1].lower()
    if ext in _BY_EXTENSION:
        return _BY_EXTENSION[ext]
    raise FileFormatError(f"{path}: cannot tell the format (expected a .urdf, .xml/.mjcf or .sdf file, "
                          f"or a root element <robot>, <mujoco> or <sdf>)")
