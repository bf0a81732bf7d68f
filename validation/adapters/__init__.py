"""Adapters: one per kinematics system, all behind one public protocol.

The protocol (what an adapter provides, its units and conventions, how it
declares what it supports) is documented in :mod:`.base`; this module is the
registry. A system is named by

- a built-in name: ``finite-screw``, ``pinocchio``, ``pytorch-kinematics``,
  ``mujoco``, ``drake``, and the scoreboard's (``peers`` extra) ``pybullet``,
  ``roboticstoolbox``, ``kinpy``, ``ikpy``, ``yourdfpy``, ``urchin``,
  ``pytransform3d``, ``mjx``; ``all`` is every built-in peer that is installed;
- a name registered by an installed package in the entry-point group
  ``finite_screw.adapters`` (``my-fk = "my_pkg.adapter:MyAdapter"`` under
  ``[project.entry-points."finite_screw.adapters"]``);
- or ``package.module:Class`` directly (``--peers my_pkg.adapter:MyAdapter``).

Third-party adapters are treated exactly like ours. The harness passes
systems around as these *specs* (strings), so a worker process or a Dask
worker resolves them itself; a ``module:Class`` must be importable there.
"""

from __future__ import annotations

import importlib

from .base import (REFERENCES, Adapter, Unsupported, file_format, import_peer, offsets, q_width,
                   urdf_kinematics_xml, urdf_mimic_joints, v_width)

__all__ = [
    "SYSTEMS",
    "PEERS",
    "PEER_MODULES",
    "REFERENCES",
    "ENTRY_POINT_GROUP",
    "Adapter",
    "Unsupported",
    "UnknownPeerError",
    "FiniteScrewAdapter",
    "PinocchioAdapter",
    "PytorchKinematicsAdapter",
    "MujocoAdapter",
    "DrakeAdapter",
    "known_systems",
    "installed_peers",
    "expand_all",
    "SCOREBOARD_PEERS",
    "resolve",
    "adapter_class",
    "load_adapter",
    "file_format",
    "import_peer",
    "urdf_mimic_joints",
    "urdf_kinematics_xml",
    "q_width",
    "v_width",
    "offsets",
]

#: The built-in systems, by name -> ``module:Class`` (imported only when used).
BUILTIN = {
    "finite-screw": "finite_screw.validation.adapters.ours:FiniteScrewAdapter",
    "pinocchio": "finite_screw.validation.adapters.pinocchio_peer:PinocchioAdapter",
    "pytorch-kinematics": "finite_screw.validation.adapters.pytorch_kinematics_peer:PytorchKinematicsAdapter",
    "mujoco": "finite_screw.validation.adapters.mujoco_peer:MujocoAdapter",
    "drake": "finite_screw.validation.adapters.drake_peer:DrakeAdapter",
    # The scoreboard's peers (docs/peers.md), installed by the ``peers`` extra.
    "pybullet": "finite_screw.validation.adapters.pybullet_peer:PybulletAdapter",
    "roboticstoolbox": "finite_screw.validation.adapters.roboticstoolbox_peer:RoboticstoolboxAdapter",
    "kinpy": "finite_screw.validation.adapters.kinpy_peer:KinpyAdapter",
    "ikpy": "finite_screw.validation.adapters.ikpy_peer:IkpyAdapter",
    "yourdfpy": "finite_screw.validation.adapters.yourdfpy_peer:YourdfpyAdapter",
    "urchin": "finite_screw.validation.adapters.urchin_peer:UrchinAdapter",
    "pytransform3d": "finite_screw.validation.adapters.pytransform3d_peer:Pytransform3dAdapter",
    "mjx": "finite_screw.validation.adapters.mjx_peer:MjxAdapter",
}
SYSTEMS = tuple(BUILTIN)
PEERS = SYSTEMS[1:]
#: The peers of the ``peers`` extra (the scoreboard's, docs/peers.md).
SCOREBOARD_PEERS = ("pybullet", "roboticstoolbox", "kinpy", "ikpy", "yourdfpy", "urchin", "pytransform3d", "mjx")
#: The library each built-in peer imports (checked with ``importlib.util.find_spec``
#: by ``finite-screw validate`` before any work, without importing it).
PEER_MODULES = {"pinocchio": "pinocchio", "pytorch-kinematics": "pytorch_kinematics", "mujoco": "mujoco",
                "drake": "pydrake", "pybullet": "pybullet", "roboticstoolbox": "roboticstoolbox",
                "kinpy": "kinpy", "ikpy": "ikpy", "yourdfpy": "yourdfpy", "urchin": "urchin",
                "pytransform3d": "pytransform3d", "mjx": "mujoco.mjx"}
ENTRY_POINT_GROUP = "finite_screw.adapters"


class UnknownPeerError(ValueError):
    """A ``--peers`` item that names no known system, or a ``module:Class`` that does not import."""


def _entry_points() -> dict[str, str]:
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def known_systems() -> dict[str, str]:
    """Every system name -> its ``module:Class``: built-ins, then entry points."""
    found = dict(BUILTIN)
    for name, value in _entry_points().items():
        found.setdefault(name, value)
    return found


def _import_class(target: str, spec: str):
    module, _, attr = target.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except ImportError as exc:
        if spec in BUILTIN:  # a missing peer library: say which extra brings it
            raise
        raise UnknownPeerError(f"peer {spec!r}: cannot import {target!r} ({exc}); "
                               f"known peers: {', '.join(known_systems())}") from exc
    except AttributeError as exc:
        raise UnknownPeerError(f"peer {spec!r}: {module!r} has no {attr!r}; "
                               f"known peers: {', '.join(known_systems())}") from exc
    return obj


#: Built-in peers that ``all`` leaves out, each for a measured reason; name them to run them.
#: mjx: XLA compiles every model's batched FK anew on the CPU, 220 s for panda's first
#: batch of 256 and 96 s per call after it (about 1 s on ur5), which would put hours into
#: ``make validate``'s all-peers sweep (docs/peers.md, "mjx").
OPT_IN = ("mjx",)


def installed_peers() -> list[str]:
    """Every built-in peer whose library is installed (found without importing it), in
    :data:`BUILTIN` order, less :data:`OPT_IN`: what ``--peers all`` means."""
    import importlib.util

    def found(module):
        try:
            return importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):  # a parent package missing
            return False
    return [p for p in PEERS if p not in OPT_IN and found(PEER_MODULES[p])]


def expand_all(peers) -> list[str]:
    """A ``--peers`` list (comma-separated string or list) with ``all`` replaced by
    :func:`installed_peers` (duplicates dropped, order kept)."""
    if isinstance(peers, str):
        peers = [p for p in peers.split(",") if p.strip()]
    out = []
    for p in peers:
        out += installed_peers() if str(p).strip() == "all" else [str(p).strip()]
    return list(dict.fromkeys(out))


def resolve(spec: str) -> str:
    """Check a system spec without importing its library; returns it stripped.

    A name must be known (built-in or entry point); ``module:Class`` must
    import and name a class. Raises :class:`UnknownPeerError` listing the
    known peers.
    """
    spec = str(spec).strip()
    known = known_systems()
    if spec in known:
        return spec
    if ":" in spec:
        cls = _import_class(spec, spec)
        if not isinstance(cls, type):
            raise UnknownPeerError(f"peer {spec!r} is not a class")
        return spec
    raise UnknownPeerError(f"unknown peer {spec!r}; known peers: {', '.join(known)} "
                           "(or package.module:Class)")


def adapter_class(spec: str):
    """The adapter class of a spec (its library is imported here)."""
    spec = str(spec).strip()
    known = known_systems()
    target = known.get(spec, spec)
    if ":" not in target:
        raise UnknownPeerError(f"unknown peer {spec!r}; known peers: {', '.join(known)}")
    return _import_class(target, spec)


def load_adapter(system: str, path, *, mimic: bool, joint_names=None):
    """Load ``path`` into ``system`` (a spec); raises whatever the system raises.

    ``joint_names`` fixes the canonical order (the harness passes the
    finite-screw model's); ``None`` keeps the system's own order.
    """
    return adapter_class(system)(path, mimic=mimic, joint_names=joint_names)


def __getattr__(name):  # the adapter classes, imported on first use
    lazy = {"FiniteScrewAdapter": "finite-screw", "PinocchioAdapter": "pinocchio",
            "PytorchKinematicsAdapter": "pytorch-kinematics", "MujocoAdapter": "mujoco",
            "DrakeAdapter": "drake", "PybulletAdapter": "pybullet",
            "RoboticstoolboxAdapter": "roboticstoolbox", "KinpyAdapter": "kinpy", "IkpyAdapter": "ikpy",
            "YourdfpyAdapter": "yourdfpy", "UrchinAdapter": "urchin",
            "Pytransform3dAdapter": "pytransform3d", "MjxAdapter": "mjx"}
    if name in lazy:
        return adapter_class(lazy[name])
    raise AttributeError(name)
