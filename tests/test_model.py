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

import numpy as np
import pytest
from robot_utils import FD_RTOL, integrate, twists_from_derivative
from toy_model import make_joint, random_q, reference_poses, tree

from finite_screw import KINDS, Robot, build_model
from finite_screw.errors import FrameNotFoundError, InvalidInputError, URDFError
from finite_screw.model import KinematicTree

REGIMES = ("uniform", "near_identity", "half_turn")
BATCH_SHAPES = ((), (1,), (4,), (2, 3))


@pytest.fixture(scope="module", params=[True, False], ids=["mimic-followed", "mimic-independent"])
def toy(request):
    t = tree()
    return Robot.from_tree(t, mimic=request.param), t, request.param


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


def test_frame_index_reads_the_model_and_never_writes_it(toy):
    """frame_index against the position in frame_names; the frozen Model's
    fields and attributes are the same before and after (no cache filled
    on first use)."""
    import dataclasses

    robot, _, _ = toy
    model = build_model(robot.model.tree)
    before = dict(vars(model))
    for i, name in enumerate(model.frame_names):
        assert model.frame_index(name) == i == model.frame_index(i) == model.frame_index(i - len(model.frame_names))
    assert vars(model).keys() == before.keys() and all(vars(model)[k] is v for k, v in before.items())
    with pytest.raises(FrameNotFoundError):
        model.frame_index("a")
    with pytest.raises(FrameNotFoundError):
        model.frame_index(len(model.frame_names))
    # A copy with other frames looks them up in its own names.
    renamed = dataclasses.replace(model, frame_names=tuple(f"x_{n}" for n in model.frame_names))
    assert renamed.frame_index("x_tip") == model.frame_index("tip")
    with pytest.raises(FrameNotFoundError):
        renamed.frame_index("tip")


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
    ref = reference_poses(robot, tree, robot.neutral, mimic)
    for name, Tf in zip(robot.frame_names, T):
        np.testing.assert_allclose(Tf, ref[name], atol=1e-14)


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
def test_fk_against_4x4_products(toy, regime, shape):
    robot, tree, mimic = toy
    rng = np.random.default_rng(7)
    q = random_q(robot, rng, regime, shape)
    T = robot.forward_kinematics(q, backend="numpy")
    assert T.shape == shape + (len(robot.frame_names), 4, 4)
    Q = q.reshape(-1, robot.nq)
    for k, Tk in enumerate(T.reshape(-1, len(robot.frame_names), 4, 4)):
        ref = reference_poses(robot, tree, Q[k], mimic)
        for name, Tf in zip(robot.frame_names, Tk):
            np.testing.assert_allclose(Tf, ref[name], atol=5e-14, err_msg=f"{name} at {regime}")


@pytest.mark.parametrize("regime", ("uniform", "half_turn"))
@pytest.mark.parametrize("reference", ("world", "local", "local_world_aligned"))
def test_jacobian_against_central_differences(toy, regime, reference):
    robot, tree, mimic = toy
    rng = np.random.default_rng(11)
    e = 1e-6
    for q in random_q(robot, rng, regime, (3,)):
        ref_T = reference_poses(robot, tree, q, mimic)
        for frame in ("b", "tip", "d", "e"):
            J = robot.jacobian(q, frame, reference, backend="numpy")
            fd = np.zeros_like(J)
            for k in range(robot.nv):
                dv = e * np.eye(robot.nv)[k]
                Tp = reference_poses(robot, tree, integrate(robot, q, dv), mimic)[frame]
                Tm = reference_poses(robot, tree, integrate(robot, q, -dv), mimic)[frame]
                fd[:, k] = twists_from_derivative((Tp - Tm) / (2 * e), ref_T[frame])[reference]
            scale = max(1.0, np.abs(fd).max())
            assert np.abs(J - fd).max() <= FD_RTOL * scale, (frame, reference)


def test_jacobian_and_pose_is_one_pass_of_both(toy):
    robot, _, _ = toy
    q = random_q(robot, np.random.default_rng(3), "uniform", (5,))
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
    t = tree()
    bad = KinematicTree("bad", "<test>", ("w", "x"), (make_joint("j", "helicoidal", "w", "x", np.eye(4)),), "w")
    with pytest.raises(URDFError, match="unknown joint kind 'helicoidal'"):
        build_model(bad)
    bad = KinematicTree("bad", "<test>", ("w", "x"),
                        (make_joint("j", "floating", "w", "x", np.eye(4), neutral=(0, 0, 1)),), "w")
    with pytest.raises(URDFError, match="neutral has 3 values"):
        build_model(bad)
    assert build_model(t).nq == 13
