"""A toy model beyond URDF for the evaluator tests, and its independent reference.

``tree()`` has a hidden node, a site, a joint axis through a point of the
child frame, ``ref``, a per-joint neutral, a ball joint, a floating joint and
a mimic follower with its own ref. ``reference_poses`` is every link's pose as
a plain product of 4x4 matrices (``origin @ T(point) @ motion @ T(-point)``
down the tree; Rodrigues and the quaternion matrix written out, no
finite_screw code); ``random_q`` samples it in the uniform, near-identity and
half-turn regimes.
"""

from __future__ import annotations

import math

import numpy as np
from robot_utils import homogeneous, quat_matrix, rodrigues

from finite_screw import Robot
from finite_screw.model import Joint, KinematicTree, Mimic

def _T(xyz=(0, 0, 0), axis=(0, 0, 1), angle=0.0) -> np.ndarray:
    return homogeneous(rodrigues(axis, angle), xyz)


def make_joint(name, kind, parent, child, origin, axis=(0, 0, 1), point=None, ref=0.0, mimic=None,
           lower=-math.inf, upper=math.inf, neutral=None):
    origin = np.asarray(origin, float)
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    point = None if point is None else np.asarray(point, float)
    return Joint(name, kind, parent, child, origin, axis, lower, upper, None, None, mimic, point, ref, neutral)


def tree() -> KinematicTree:
    """world -> j1 (revolute through a point, ref) -> a (hidden) -> j2 (prismatic) -> b (body)
    -> fixed -> tip (site); world -> jb (ball about a point) -> c -> jf (floating) -> d;
    b -> jm (revolute mimicking j1, with its own ref) -> e."""
    joints = (
        make_joint("j1", "revolute", "world", "a", _T((0.1, 0.2, 0.3), (1, 0, 0), 0.4), axis=(0, 1, 1),
               point=(0.05, -0.1, 0.2), ref=0.3, lower=-2, upper=2),
        make_joint("j2", "prismatic", "a", "b", np.eye(4), axis=(1, 0, 0), ref=-0.2, lower=-1, upper=1),
        make_joint("tip_weld", "fixed", "b", "tip", _T((0, 0, 0.15), (0, 1, 0), 1.0)),
        make_joint("jb", "ball", "world", "c", _T((-0.3, 0.0, 0.1), (0, 0, 1), 2.0), point=(0.0, 0.1, -0.05)),
        make_joint("jf", "floating", "c", "d", _T((0.2, 0.2, 0.0), (1, 1, 0), 0.7),
               neutral=(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)),
        make_joint("jm", "revolute", "b", "e", _T((0.0, 0.3, 0.0), (0, 0, 1), 0.2), axis=(0, 0, 1),
               mimic=Mimic("j1", -1.5, 0.25), ref=0.1),
    )
    links = ("world", "a", "b", "tip", "c", "d", "e")
    roles = {"a": "hidden", "b": "body", "tip": "site", "c": "body", "d": "body", "e": "body"}
    return KinematicTree("toy", "<test>", links, joints, "world", roles)


def reference_poses(robot: Robot, tree: KinematicTree, q: np.ndarray, mimic: bool) -> dict:
    """Every link's pose, ``origin @ T(p) @ motion(x) @ T(-p)`` down the tree (no finite_screw code)."""
    value = {}
    for info in robot.joints:
        value[info.name] = q[info.q_slice]
    T = {tree.root: np.eye(4)}
    for link in tree.links[1:]:
        j = tree.parent_joint(link)
        p = np.zeros(3) if j.point is None else j.point
        if j.type == "fixed":
            motion = np.eye(4)
        elif j.type in ("revolute", "prismatic"):
            if j.mimic is not None and mimic:
                x = j.mimic.multiplier * value[j.mimic.joint][0] + j.mimic.offset
            else:
                x = value[j.name][0]
            x -= j.ref
            motion = _T(axis=j.axis, angle=x) if j.type == "revolute" else _T(x * j.axis)
        elif j.type == "ball":
            motion = homogeneous(quat_matrix(value[j.name]))
        else:  # floating
            v = value[j.name]
            motion = homogeneous(quat_matrix(v[3:]), v[:3])
        T[link] = T[j.parent] @ j.origin @ _T(p) @ motion @ _T(-p)
    return T


def random_q(robot: Robot, rng, regime: str, shape=()) -> np.ndarray:
    q = np.empty(shape + (robot.nq,))
    for j in robot.joints:
        s = j.q_slice
        if j.type in ("ball", "floating"):
            quat = rng.normal(size=shape + (4,))
            if regime == "near_identity":
                quat = np.concatenate([1e-7 * quat[..., :3], np.ones(shape + (1,))], axis=-1)
            elif regime == "half_turn":  # a rotation by exactly pi: qw = 0
                quat[..., 3] = 0.0
            quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
            q[..., s.stop - 4: s.stop] = quat
            if j.type == "floating":
                q[..., s.start: s.start + 3] = rng.uniform(-1, 1, shape + (3,))
        else:
            if regime == "near_identity":
                q[..., s] = robot.neutral[s] + 1e-7 * rng.normal(size=shape + (1,))
            elif regime == "half_turn" and j.type == "revolute":
                # q - ref = pi for the joint itself
                q[..., s] = math.pi + robot.neutral[s]
            else:
                q[..., s] = rng.uniform(-1.5, 1.5, shape + (1,))
    return q
