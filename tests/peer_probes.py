"""Shared by the scoreboard peers' probe tests (tests/test_peers_<library>.py): the
probe files, the skip with install advice, a Rodrigues reference, and one agreement
check of an adapter against Pinocchio, the independent peer."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

PROBES = Path(__file__).resolve().parents[1] / "robots" / "probes"
ADVICE = "pip install 'finite-screw[peers]'"


def need(module: str):
    """Import ``module`` or skip the test, naming the extra that installs it."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        pytest.skip(f"{module} is not installed: {ADVICE}")
    return pytest.importorskip(module)


def rot_z(angle: float) -> np.ndarray:
    """Rodrigues' formula about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def agrees_with_pinocchio(spec: str, robot: str = "panda", configs: int = 16, references=None):
    """``spec``'s FK (every frame both report) and its Jacobians of the registry's end
    effector against Pinocchio on ``robot``; returns the worst (FK, Jacobian) errors."""
    pytest.importorskip("pinocchio")
    from finite_screw import registry
    from finite_screw.validation.adapters import load_adapter
    from finite_screw.validation.sampling import sample

    path = registry.model_path(robot)
    pin = load_adapter("pinocchio", path, mimic=False)
    peer = load_adapter(spec, path, mimic=False, joint_names=list(pin.joint_names))
    Q = sample(pin.joint_types, pin.lower, pin.upper, configs, 0).Q
    frames = [f for f in pin.frame_names if f in peer.frame_names]
    assert len(frames) >= 10
    fk = float(np.abs(peer.fk(Q, frames) - pin.fk(Q, frames)).max())
    ee = registry.end_effector(robot)
    jac = 0.0
    for reference in (references if references is not None else peer.references):
        jac = max(jac, float(np.abs(peer.jacobian(Q, ee, reference) - pin.jacobian(Q, ee, reference)).max()))
    return fk, jac
