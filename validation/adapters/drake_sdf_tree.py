"""Drake on an SDF whose loops it refuses: the file's tree with its loop joints removed.

Drake 1.51 refuses SDF loops ("Drake currently does not support automatic
modeling" of loops), so the closed-loop sweep (validation/closed_loops.py,
Cassie's rows) reads the file with the joints that finite-screw records as
closures (loop joints, ``gearbox`` joints: ``robot.closures``) removed, sets
Drake's joints from our ``q`` by name, and compares the link poses; the loops'
gaps are then measured on Drake's poses (docs/sdf.md, "Loops").
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np


def drake_tree(path: Path, robot):
    """Drake's plant of an SDF with its loop and gearbox joints removed (Drake 1.51 refuses
    SDF loops) and its visuals, collisions and plugins dropped (no meshes needed)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    text = path.read_text()
    loops = {c.name for c in robot.closures}
    for tag in ("visual", "collision", "plugin"):
        text = re.sub(rf"<{tag}\b.*?</{tag}>", "", text, flags=re.S)
    text = re.sub(r'<joint name="([^"]+)".*?</joint>', lambda m: "" if m.group(1) in loops else m.group(0),
                  text, flags=re.S)
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(text, "sdf")
    plant.Finalize()
    return plant


def drake_link_poses(plant, robot, q, links) -> np.ndarray:
    """``(len(links), 4, 4)``: Drake's link poses with its joints set from our ``q`` (a ball
    joint's quaternion as Drake's roll-pitch-yaw; a parentless link at our pose)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    ctx = plant.CreateDefaultContext()
    for j in robot.joints:
        dj = plant.GetJointByName(j.name)
        if j.type == "ball":
            x, y, z, w = q[j.q_index:j.q_index + 4]
            dj.set_angles(ctx, RollPitchYaw(RotationMatrix(Quaternion(w, x, y, z))).vector())
        elif j.type == "prismatic":
            dj.set_translation(ctx, q[j.q_index])
        else:
            dj.set_angle(ctx, q[j.q_index])
    T_ours = robot.forward_kinematics(q, links)
    for name, T in zip(links, T_ours):
        body = plant.GetBodyByName(name)
        if (body.is_floating_base_body() if hasattr(body, "is_floating_base_body") else body.is_floating()):
            plant.SetFreeBodyPose(ctx, body, RigidTransform(T))
    return np.array([plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(n)).GetAsMatrix4() for n in links])
