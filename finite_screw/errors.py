"""The exceptions finite-screw raises.

Every error subclasses ``ValueError`` or ``KeyError`` so that callers who
catch the builtin types keep working, and every message names the argument,
file or element at fault.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "InvalidInputError",
    "HalfTurnError",
    "FileFormatError",
    "URDFError",
    "MJCFError",
    "SDFError",
    "NotFoundError",
    "FrameNotFoundError",
    "JointNotFoundError",
    "RobotNotFoundError",
    "RobotDataNotFoundError",
]


class InvalidInputError(ValueError):
    """An argument has the wrong shape, a non-finite entry, or a bad value."""


class HalfTurnError(InvalidInputError):
    """The plain quasi-vector (Eq. 3) is infinite: the rotation is a half-turn."""


class FileFormatError(InvalidInputError):
    """A robot description file cannot be turned into a kinematic tree.

    The message names the file (or ``<string>``), the element at fault and,
    where the reader knows it, the line.
    """


class URDFError(FileFormatError):
    """A URDF cannot be turned into a kinematic tree."""


class MJCFError(FileFormatError):
    """An MJCF (MuJoCo XML) file cannot be turned into a kinematic tree."""


class SDFError(FileFormatError):
    """An SDF file cannot be turned into a kinematic tree."""


class RobotDataNotFoundError(InvalidInputError, FileNotFoundError):
    """A robot's data (example-robot-data, a URDF file) is not on this machine.

    Also a FileNotFoundError, so ``except FileNotFoundError`` keeps working.
    """


class NotFoundError(KeyError):
    """A name is not known; the message lists the closest known names."""

    def __init__(self, kind: str, name: str, known: Iterable[str]):
        known = list(known)
        close = difflib.get_close_matches(str(name), known, n=5, cutoff=0.4)
        hint = f"; closest: {', '.join(close)}" if close else ""
        self.name = name
        self.message = f"unknown {kind} {name!r} ({len(known)} known{hint})"
        super().__init__(self.message)

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.message


class FrameNotFoundError(NotFoundError):
    def __init__(self, name: str, known: Iterable[str]):
        super().__init__("frame", name, known)


class JointNotFoundError(NotFoundError):
    def __init__(self, name: str, known: Iterable[str]):
        super().__init__("joint", name, known)


class RobotNotFoundError(NotFoundError):
    def __init__(self, name: str, known: Iterable[str]):
        super().__init__("robot", name, known)


class SDFWarning(UserWarning):
    """An SDF file that libsdformat reads leniently: read the same way, and said.

    The message names the file, the element and its line (docs/sdf.md lists
    the cases: an element newer than the file's declared version, a number
    followed by stray characters where kinematics does not use it).
    """


__all__ += ["SDFWarning"]


class MJCFWarning(UserWarning):
    """An MJCF element that kinematics leaves out, said with its file and line
    (an ``<equality>`` of a kind no closure records: ``tendon``, ``flex``, ``distance``)."""


__all__ += ["MJCFWarning"]
