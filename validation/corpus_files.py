"""The corpus sweep's files: which models the pip packages ship, and what they use.

:func:`find_files` lists the MJCF (root ``<mujoco>``), URDF and SDF files of an
installed corpus package (:data:`PACKAGES`; ``make corpus`` installs them with
``--no-deps``, since the XML is all the sweep needs), :func:`sdf_files` those
and the drake wheel's SDF files, and :func:`model_features` the MJCF features a
model uses, by which the report attributes a peer's disagreement. Nothing here
imports a peer: the packages are found with ``importlib.util.find_spec``.
"""

from __future__ import annotations

import importlib.util
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["PACKAGES", "INSTALL", "package_dir", "root_tag", "find_files", "sdf_files", "model_texts",
           "model_features"]

PACKAGES = ("dm_control", "gymnasium_robotics", "gymnasium", "robosuite", "robosuite_models")
#: How to install the corpus packages (named when none is installed).
INSTALL = ("pip install --no-deps dm-control gymnasium-robotics gymnasium robosuite robosuite-models "
           "(or: make corpus)")


def package_dir(package: str) -> Path | None:
    """The installed folder of ``package``, found without importing it
    (importing dm_control would need its dependencies)."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0])


def root_tag(path: Path) -> str | None:
    """The root element's tag (namespace dropped), or None for a file that is not XML."""
    try:
        for _, element in ET.iterparse(path, events=("start",)):
            return element.tag.rsplit("}", 1)[-1]
    except (ET.ParseError, OSError):
        return None
    return None


def find_files(package: str) -> dict[str, list[Path]]:
    """``{"mjcf": [...], "urdf": [...], "sdf": [...]}`` of one installed package."""
    base = package_dir(package)
    out = {"mjcf": [], "urdf": [], "sdf": []}
    if base is None:
        return out
    for path in sorted(base.rglob("*")):
        if path.suffix == ".xml" and root_tag(path) == "mujoco":
            out["mjcf"].append(path)
        elif path.suffix == ".urdf":
            out["urdf"].append(path)
        elif path.suffix in (".sdf", ".world"):
            out["sdf"].append(path)
    return out


def sdf_files() -> list[Path]:
    """SDF files of the corpus packages, of example-robot-data, finite-screw's
    own (robots/sdf/: one per SDFormat version rule and joint type, docs/sdf.md)
    and of the drake wheel."""
    from .adapters.drake_peer import bundled_sdf_files

    return ([p for package in PACKAGES for p in find_files(package)["sdf"]] + _erd_sdf_files()
            + sorted(own_sdf_dir().glob("*.sdf")) + bundled_sdf_files())


def own_sdf_dir() -> Path:
    """robots/sdf/ (installed as ``finite_screw.robot_data``)."""
    spec = importlib.util.find_spec("finite_screw.robot_data")
    return Path(list(spec.submodule_search_locations)[0]) / "sdf"


def _erd_sdf_files() -> list[Path]:
    """example-robot-data's SDF files (cassie's), none when it is not installed."""
    from finite_screw.errors import RobotDataNotFoundError
    from finite_screw.registry import examples_robot_data_dir

    try:
        return sorted(examples_robot_data_dir().rglob("*.sdf"))
    except RobotDataNotFoundError:
        return []


def model_texts(path: Path, seen=None) -> list[str]:
    """The text of a model file and of the files it includes."""
    seen = set() if seen is None else seen
    if path in seen or not path.is_file():
        return []
    seen.add(path)
    text = path.read_text(errors="replace")
    out = [text]
    for name in re.findall(r"<include\s+file=[\"']([^\"']+)", text):
        for base in (_seen_root(seen), path.parent):
            if (base / name).is_file():
                out += model_texts(base / name, seen)
                break
    return out


def _seen_root(seen) -> Path:
    """The folder of the first file read: MuJoCo resolves includes from the top file's."""
    return next(iter(seen)).parent


def model_features(path: Path, tree) -> list[str]:
    """MJCF features a model uses, for attributing a peer's disagreement."""
    text = "\n".join(model_texts(path))
    found = []
    for key, label in (("<include", "include"), ("<frame", "frame"), ("<replicate", "replicate"),
                       ("childclass", "childclass"), ("type=\"ball\"", "ball joint"), (" ref=", "joint ref")):
        if key in text:
            found.append(label)
    if re.search(r"eulerseq=[\"'][^\"']*[XYZ]", text):
        found.append("uppercase (extrinsic) eulerseq")
    elif "eulerseq" in text:
        found.append("eulerseq")
    for v in re.findall(r"axisangle=[\"']([^\"']+)", text):
        try:
            x = [float(t) for t in v.split()]
        except ValueError:
            continue
        if len(x) == 4 and abs(math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2) - 1) > 1e-9:
            found.append("axisangle with a non-unit axis")
            break
    for block in re.findall(r"<default\b.*?</default>", text, re.S):
        if re.search(r"<joint\b[^>]*\spos=", block):
            found.append("joint pos from <default>")
            break
    if tree is not None:
        top = [j for j in tree.joints if j.parent == "world" and tree.roles.get(j.child) != "site"]
        if len(top) > 1:
            found.append("several top-level trees")
        if any(j.type == "fixed" and not np.allclose(j.origin, np.eye(4)) for j in top):
            found.append("top-level body without a joint, posed")
        if any(tree.roles.get(j.child) == "hidden" for j in tree.joints):
            found.append("several joints in one body")
    return found
