"""The model layer: KinematicTree -> build_model -> Model, read by the numpy evaluator.

What a reader can hand over beyond URDF — hidden nodes (an MJCF body with two
joints), sites, a joint axis through a point of the child frame, ``ref``
(the value at which the child sits at its origin), a per-joint neutral, ball
joints — checked against an independent reference: each node's pose as a
plain product of 4x4 matrices (``origin @ T(point) @ motion @ T(-point)``
down the tree, Rodrigues' formula and the quaternion matrix written out),
and Jacobians against central differences of that reference.

Where a change belongs when a joint kind is added (docs/model.md):
``finite_screw.model.KINDS`` (its widths, bounds, neutral, velocity basis),
one branch of ``build_model`` if its screw needs more than ``xi``/``K``, and
one function per evaluator: ``evaluators/numpy.py`` (``_MOTION``), the
compiled and the torch evaluators. These tests are where it is checked first.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from robot_utils import FD_RTOL, homogeneous, integrate, quat_matrix, rodrigues, twists_from_derivative

from finite_screw import KINDS, Robot, build_model
from finite_screw.errors import FrameNotFoundError, InvalidInputError, URDFError
from finite_screw.model import Joint, KinematicTree, Mimic

REGIMES = ("uniform", "near_identity", "half_turn")
BATCH_SHAPES = ((), (1,), (4,), (2, 3))


def _T(xyz=(0, 0, 0), axis=(0, 0, 1), angle=0.0) -> np.ndarray:
    return homogeneous(rodrigues(axis, angle), xyz)


def _joint(name, kind, parent, child, origin, axis=(0, 0, 1), point=None, ref=0.0, mimic=None,
           lower=-math.inf, upper=math.inf, neutral=None):
    origin = np.asarray(origin, float)
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    point = None if point is None else np.asarray(point, float)
    return Joint(name, kind, parent, child, origin, axis, lower, upper, None, None, mimic, point, ref, neutral)


def _tree() -> KinematicTree:
    """world -> j1 (revolute through a point, ref) -> a (hidden) -> j2 (prismatic) -> b (body)
    -> fixed -> tip (site); world -> jb (ball about a point) -> c -> jf (floating) -> d;
    b -> jm (revolute mimicking j1, with its own ref) -> e."""
    joints = (
        _joint("j1", "revolute", "world", "a", _T((0.1, 0.2, 0.3), (1, 0, 0), 0.4), axis=(0, 1, 1),
               point=(0.05, -0.1, 0.2), ref=0.3, lower=-2, upper=2),
        _joint("j2", "prismatic", "a", "b", np.eye(4), axis=(1, 0, 0), ref=-0.2, lower=-1, upper=1),
        _joint("tip_weld", "fixed", "b", "tip", _T((0, 0, 0.15), (0, 1, 0), 1.0)),
        _joint("jb", "ball", "world", "c", _T((-0.3, 0.0, 0.1), (0, 0, 1), 2.0), point=(0.0, 0.1, -0.05)),
        _joint("jf", "floating", "c", "d", _T((0.2, 0.2, 0.0), (1, 1, 0), 0.7),
               neutral=(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)),
        _joint("jm", "revolute", "b", "e", _T((0.0, 0.3, 0.0), (0, 0, 1), 0.2), axis=(0, 0, 1),
               mimic=Mimic("j1", -1.5, 0.25), ref=0.1),
    )
    links = ("world", "a", "b", "tip", "c", "d", "e")
    roles = {"a": "hidden", "b": "body", "tip": "site", "c": "body", "d": "body", "e": "body"}
    return KinematicTree("toy", "<test>", links, joints, "world", roles)


def _reference_poses(robot: Robot, tree: KinematicTree, q: np.ndarray, mimic: bool) -> dict:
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


def _random_q(robot: Robot, rng, regime: str, shape=()) -> np.ndarray:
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


@pytest.fixture(scope="module", params=[True, False], ids=["mimic-followed", "mimic-independent"])
def toy(request):
    tree = _tree()
    return Robot.from_tree(tree, mimic=request.param), tree, request.param


def test_frames_skip_hidden_nodes(toy):
    robot, _, _ = toy
    # Depth-first, children in file order: b's children are tip, then e.
    assert robot.frame_names == ("world", "b", "tip", "e", "c", "d")
    assert robot.frame_roles == ("link", "body", "site", "body", "body", "body")
    assert robot.model.node_names == ("world", "a", "b", "tip", "e", "c", "d")
    # A frame's parent is the nearest frame above it: b hangs below the hidden a.
    assert robot.tree["b"] == ("world", "j2")
    assert robot.tree["tip"] == ("b", "tip_weld")
    with pytest.raises(FrameNotFoundError):
        robot.frame_index("a")


def test_widths_limits_and_neutral(toy):
    robot, _, mimic = toy
    names = ["j1", "j2"] + ([] if mimic else ["jm"]) + ["jb", "jf"]
    assert list(robot.joint_names) == names
    nq = {"j1": 1, "j2": 1, "jb": 4, "jf": 7, "jm": 1}
    nv = {"j1": 1, "j2": 1, "jb": 3, "jf": 6, "jm": 1}
    assert robot.nq == sum(nq[n] for n in names) and robot.nv == sum(nv[n] for n in names)
    by = {j.name: j for j in robot.joints}
    # neutral: a 1-DoF joint's ref, a ball's identity, the floating joint's own neutral.
    np.testing.assert_array_equal(robot.neutral[by["j1"].q_slice], [0.3])
    np.testing.assert_array_equal(robot.neutral[by["j2"].q_slice], [-0.2])
    np.testing.assert_array_equal(robot.neutral[by["jb"].q_slice], [0, 0, 0, 1])
    np.testing.assert_array_equal(robot.neutral[by["jf"].q_slice], [0.1, 0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(robot.lower[by["j1"].q_slice], [-2])
    np.testing.assert_array_equal(robot.upper[by["jb"].q_slice], [1, 1, 1, 1])


def test_neutral_is_the_written_pose(toy):
    """At q = neutral every child sits at its origin (refs honoured), whatever ref says."""
    robot, tree, mimic = toy
    T = robot.forward_kinematics(robot.neutral, backend="numpy")
    ref = _reference_poses(robot, tree, robot.neutral, mimic)
    for name, Tf in zip(robot.frame_names, T):
        np.testing.assert_allclose(Tf, ref[name], atol=1e-14)


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
def test_fk_against_4x4_products(toy, regime, shape):
    robot, tree, mimic = toy
    rng = np.random.default_rng(7)
    q = _random_q(robot, rng, regime, shape)
    T = robot.forward_kinematics(q, backend="numpy")
    assert T.shape == shape + (len(robot.frame_names), 4, 4)
    Q = q.reshape(-1, robot.nq)
    for k, Tk in enumerate(T.reshape(-1, len(robot.frame_names), 4, 4)):
        ref = _reference_poses(robot, tree, Q[k], mimic)
        for name, Tf in zip(robot.frame_names, Tk):
            np.testing.assert_allclose(Tf, ref[name], atol=5e-14, err_msg=f"{name} at {regime}")


@pytest.mark.parametrize("regime", ("uniform", "half_turn"))
@pytest.mark.parametrize("reference", ("world", "local", "local_world_aligned"))
def test_jacobian_against_central_differences(toy, regime, reference):
    robot, tree, mimic = toy
    rng = np.random.default_rng(11)
    e = 1e-6
    for q in _random_q(robot, rng, regime, (3,)):
        ref_T = _reference_poses(robot, tree, q, mimic)
        for frame in ("b", "tip", "d", "e"):
            J = robot.jacobian(q, frame, reference, backend="numpy")
            fd = np.zeros_like(J)
            for k in range(robot.nv):
                dv = e * np.eye(robot.nv)[k]
                Tp = _reference_poses(robot, tree, integrate(robot, q, dv), mimic)[frame]
                Tm = _reference_poses(robot, tree, integrate(robot, q, -dv), mimic)[frame]
                fd[:, k] = twists_from_derivative((Tp - Tm) / (2 * e), ref_T[frame])[reference]
            scale = max(1.0, np.abs(fd).max())
            assert np.abs(J - fd).max() <= FD_RTOL * scale, (frame, reference)


def test_jacobian_and_pose_is_one_pass_of_both(toy):
    robot, _, _ = toy
    q = _random_q(robot, np.random.default_rng(3), "uniform", (5,))
    J, T = robot.jacobian_and_pose(q, "d", "local", backend="numpy")
    np.testing.assert_array_equal(J, robot.jacobian(q, "d", "local", backend="numpy"))
    np.testing.assert_allclose(T, robot.forward_kinematics(q, ["d"], backend="numpy")[:, 0], atol=0)


def test_zero_ball_quaternion_is_refused(toy):
    robot, _, _ = toy
    q = robot.neutral.copy()
    q[[j for j in robot.joints if j.name == "jb"][0].q_slice] = 0.0
    with pytest.raises(InvalidInputError, match="ball joint's quaternion"):
        robot.forward_kinematics(q, backend="numpy")


def test_kinds_table_is_consistent():
    for name, kind in KINDS.items():
        assert kind.name == name
        assert len(kind.neutral) == kind.nq
        if kind.basis is not None:
            assert kind.basis.shape == (kind.nv, 6)
        if kind.bounds is not None:
            assert len(kind.bounds[0]) == len(kind.bounds[1]) == kind.nq


def test_unknown_kind_and_bad_neutral_are_refused():
    t = _tree()
    bad = KinematicTree("bad", "<test>", ("w", "x"), (_joint("j", "helicoidal", "w", "x", np.eye(4)),), "w")
    with pytest.raises(URDFError, match="unknown joint kind 'helicoidal'"):
        build_model(bad)
    bad = KinematicTree("bad", "<test>", ("w", "x"),
                        (_joint("j", "floating", "w", "x", np.eye(4), neutral=(0, 0, 1)),), "w")
    with pytest.raises(URDFError, match="neutral has 3 values"):
        build_model(bad)
    assert build_model(t).nq == 13
