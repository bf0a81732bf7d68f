"""finite-screw's own SDF files (robots/sdf/, one per version rule and joint
type, docs/sdf.md) against Drake's parser: every link's pose at random q, to
1e-12. Also that each loads with exactly the warnings its rules call for.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.errors import SDFWarning

FILES = sorted((Path(__file__).resolve().parents[1] / "robots" / "sdf").glob("*.sdf"))
#: The files written to warn (docs/sdf.md, "Leniency and its warnings"): element -> count.
WARNS = {"relative_to_in_1_6.sdf": {"<pose>": 3, "<xyz>": 1, "<velocity>": 1}}


def load(path: Path) -> tuple[Robot, list]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = Robot.from_sdf(path)
    return robot, [w for w in caught if issubclass(w.category, SDFWarning)]


def test_the_files_are_there():
    assert len(FILES) >= 8
    versions = {p.read_text().split('<sdf version="')[1].split('"')[0] for p in FILES}
    assert {"1.4", "1.5", "1.6", "1.7", "1.9", "1.10"} <= versions


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_warnings(path):
    _, caught = load(path)
    got: dict[str, int] = {}
    for w in caught:
        element = str(w.message).split(": ")[1]
        assert str(w.message).startswith(f"{path}:"), w.message  # names the file and line
        got[element] = got.get(element, 0) + 1
    assert got == WARNS.get(path.name, {})


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_agrees_with_drake(path):
    pytest.importorskip("pydrake", reason="drake is not installed")
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RollPitchYaw, RotationMatrix
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    robot, _ = load(path)
    plant = MultibodyPlant(0.0)
    instances = Parser(plant).AddModels(str(path))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    by_name = {plant.GetModelInstanceName(i): i for i in instances}

    def instance(scoped: str):
        *scope, short = scoped.split("::")
        inst = by_name.get("::".join([robot.name] + scope)) if scope else by_name[robot.name]
        return (inst, short) if inst is not None else (by_name[robot.name], scoped)  # a flattened name

    rng = np.random.default_rng(0)
    for c in range(6):
        q = robot.neutral.copy()
        for j in robot.joints if c else ():
            if j.type == "ball":
                u = rng.normal(size=4)
                q[j.q_slice] = u / np.linalg.norm(u)
            else:
                lo, hi = robot.lower[j.q_index], robot.upper[j.q_index]
                q[j.q_index] = rng.uniform(lo if math.isfinite(lo) else -3.0, hi if math.isfinite(hi) else 3.0)
        x = plant.GetPositions(ctx)  # free bodies (links no joint moves) stay at their default pose
        for j in robot.joints:
            base = j.name.split("::axis2")[0]
            inst, short = instance(base)
            try:
                J = plant.GetJointByName(short, inst)
            except RuntimeError:  # Drake files a joint under its child's model instance
                J = plant.GetJointByName(short)
            start = J.position_start()
            if j.type == "ball":  # Drake's BallRpyJoint
                qx, qy, qz, qw = q[j.q_slice] / np.linalg.norm(q[j.q_slice])
                x[start:start + 3] = RollPitchYaw(RotationMatrix(Quaternion(qw, qx, qy, qz))).vector()
            else:  # 1-DoF (the screw's coordinate is its angle), or one angle of a universal joint
                x[start + j.name.endswith("::axis2")] = q[j.q_index]
        plant.SetPositions(ctx, x)
        P = robot.forward_kinematics(q, backend="numpy")
        for k, name in enumerate(robot.frame_names[1:], start=1):
            inst, short = instance(name)
            X = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(short, inst)).GetAsMatrix4()
            assert np.abs(P[k] - X).max() < 1e-12, (name, c)
