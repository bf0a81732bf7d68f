"""Bad input to Robot: our own exception types (ValueError / KeyError
subclasses from finite_screw.errors), each naming the argument at fault."""

from __future__ import annotations

import numpy as np
import pytest

from finite_screw import Robot, robots
from finite_screw.errors import FrameNotFoundError, InvalidInputError, NotFoundError, URDFError

from robot_utils import random_tree_urdf


@pytest.fixture(scope="module")
def panda():
    return Robot.from_urdf(robots.urdf_path("panda"))  # nq = nv = 8 (one finger follows the other)


@pytest.fixture(scope="module")
def flying():
    return Robot.from_urdf(robots.urdf_path("ur5"), floating_base=True)  # nq 13, nv 12


def calls(robot):
    """Every public method that takes q, as a one-argument function."""
    frame = robot.frame_names[-1]
    qdot = np.zeros(robot.nv)
    return {
        "forward_kinematics": robot.forward_kinematics,
        "jacobian": lambda q: robot.jacobian(q, frame),
        "jacobian_local": lambda q: robot.jacobian(q, frame, "local"),
        "frame_velocity": lambda q: robot.frame_velocity(q, qdot, frame),
        "joint_screws": robot.joint_screws,
        "finite_screws": robot.finite_screws,
        "check_q": robot.check_q,
    }


METHODS = ["forward_kinematics", "jacobian", "jacobian_local", "frame_velocity", "joint_screws", "finite_screws",
           "check_q"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", [(), (7,), (9,), (2, 7), (8, 2), (3, 1, 9)], ids=str)
def test_q_of_wrong_shape(panda, method, shape):
    assert panda.nq == 8
    with pytest.raises(InvalidInputError, match=r"^q: expected shape \(\.\.\., 8\)") as info:
        calls(panda)[method](np.zeros(shape))
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
def test_q_not_finite(panda, method, bad):
    q = np.zeros((2, 3, 8))
    q[1, 2, 5] = bad
    with pytest.raises(InvalidInputError, match=r"^q: 1 non-finite.*\(1, 2, 5\)"):
        calls(panda)[method](q)


@pytest.mark.parametrize("q", [["a"] * 8, {"x": 1}, None], ids=["strings", "dict", "none"])
def test_q_not_numbers(panda, q):
    with pytest.raises(InvalidInputError, match="^q: "):
        panda.forward_kinematics(q)


def test_zero_quaternion_names_q(flying):
    q = np.zeros(flying.nq)  # [x y z qx qy qz qw] all zero
    with pytest.raises(InvalidInputError, match="^q: .*quaternion"):
        flying.forward_kinematics(q)


def test_unnormalised_quaternion_is_a_rotation(flying):
    """A quaternion that is not unit is normalised (it is not an error)."""
    q = np.zeros(flying.nq)
    q[3:7] = [0.0, 0.0, 0.6, 0.8]
    q2 = q.copy()
    q2[3:7] *= 3.0
    np.testing.assert_allclose(flying.forward_kinematics(q2), flying.forward_kinematics(q), atol=1e-15)


IDENTITY_Q = np.array([0.0] * 6 + [1.0] + [0.0] * 6)  # ur5 on a free-flyer at its home


@pytest.mark.parametrize("shape", [(), (11,), (2, 13), (3, 11)], ids=str)
def test_qdot_of_wrong_shape(flying, shape):
    with pytest.raises(InvalidInputError, match=r"^v: expected shape \(\.\.\., 12\)"):
        flying.frame_velocity(IDENTITY_Q, np.zeros(shape), "tool0")


def test_qdot_not_finite(flying):
    qdot = np.zeros(12)
    qdot[4] = np.nan
    with pytest.raises(InvalidInputError, match="^v: "):
        flying.frame_velocity(IDENTITY_Q, qdot, "tool0")


@pytest.mark.parametrize("frame", ["panda_link77", "panda_hnd", "Panda_link7", "", "world "])
def test_unknown_frame(panda, frame):
    q = np.zeros(panda.nq)
    for method in (lambda: panda.jacobian(q, frame), lambda: panda.frame_velocity(q, np.zeros(panda.nv), frame),
                   lambda: panda.frame_index(frame)):
        with pytest.raises(FrameNotFoundError) as info:
            method()
        assert isinstance(info.value, KeyError) and isinstance(info.value, NotFoundError)
        message = str(info.value)
        assert message.startswith(f"unknown frame {frame!r}") and f"({len(panda.frame_names)} known" in message


def test_unknown_frame_lists_close_names(panda):
    with pytest.raises(FrameNotFoundError) as info:
        panda.jacobian(np.zeros(panda.nq), "panda_link77")
    closest = str(info.value).split("closest: ")[1].rstrip(")").split(", ")
    assert "panda_link7" in closest and all(c in panda.frame_names for c in closest)
    assert info.value.name == "panda_link77"


@pytest.mark.parametrize("frame", [len, 3.5, None, (1,)], ids=["function", "float", "none", "tuple"])
def test_frame_of_wrong_type(panda, frame):
    with pytest.raises(FrameNotFoundError):
        panda.jacobian(np.zeros(panda.nq), frame)


def test_frame_by_index(panda):
    """Integers index frame_names (negative from the end); out of range is unknown."""
    F = len(panda.frame_names)
    q = np.zeros(panda.nq)
    np.testing.assert_array_equal(panda.jacobian(q, -1), panda.jacobian(q, panda.frame_names[-1]))
    for bad in (F, -F - 1, 10**6):
        with pytest.raises(FrameNotFoundError):
            panda.jacobian(q, bad)
    with pytest.raises(FrameNotFoundError):
        panda.jacobian(q, True)  # a bool is not an index


@pytest.mark.parametrize("reference", ["WORLD", "global", "local world aligned", "", None, 0])
def test_bad_reference(panda, reference):
    q = np.zeros(panda.nq)
    for method in (lambda: panda.jacobian(q, "panda_hand", reference),
                   lambda: panda.frame_velocity(q, np.zeros(panda.nv), "panda_hand", reference)):
        with pytest.raises(InvalidInputError, match="^reference: expected one of") as info:
            method()
        assert isinstance(info.value, ValueError)


def test_bad_reference_is_reported_before_q(panda):
    with pytest.raises(InvalidInputError, match="^reference"):
        panda.jacobian(np.full(3, np.nan), "panda_hand", "LOCAL")


@pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2)], ids=str)
def test_output_shapes(panda, flying, shape):
    """q of batch shape (), (1,), (3, 1, 2): every result keeps it in front.
    (Values per element are checked in test_robots.py::test_batch_shapes.)"""
    for robot in (panda, flying):
        q = np.zeros(shape + (robot.nq,))
        if robot is flying:
            q[..., 6] = 1.0
        F, nv = len(robot.frame_names), robot.nv
        assert robot.forward_kinematics(q).shape == shape + (F, 4, 4)
        assert robot.finite_screws(q).homogeneous.shape == shape + (F, 8)
        assert robot.joint_screws(q).shape == shape + (nv, 6)
        for ref in ("world", "local", "local_world_aligned"):
            assert robot.jacobian(q, robot.frame_names[-1], ref).shape == shape + (6, nv)
        assert robot.frame_velocity(q, np.zeros(shape + (nv,)), 0).shape == shape + (6,)


def test_q_and_qdot_batches_broadcast(panda):
    """q (3, nq) with qdot (nv,): numpy broadcasting over the batch."""
    q = np.random.default_rng(0).uniform(-1, 1, (3, panda.nq))
    qdot = np.random.default_rng(1).normal(size=panda.nv)
    V = panda.frame_velocity(q, qdot, "panda_hand")
    assert V.shape == (3, 6)
    for k in range(3):
        np.testing.assert_allclose(V[k], panda.jacobian(q[k], "panda_hand") @ qdot, atol=1e-14)


def test_inputs_are_not_modified(panda):
    q = np.random.default_rng(0).uniform(-1, 1, (2, panda.nq))
    before = q.copy()
    panda.forward_kinematics(q)
    panda.jacobian(q, "panda_hand", "local")
    panda.joint_screws(q)
    np.testing.assert_array_equal(q, before)


def test_integer_and_list_q_are_accepted(panda):
    np.testing.assert_array_equal(panda.forward_kinematics([0] * 8), panda.forward_kinematics(np.zeros(8)))


def test_ur3_urdf_is_refused():
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(robots.urdf_path("ur3_empty"))
    assert isinstance(info.value, ValueError) and "ur3.urdf" in str(info.value)


def test_bad_urdf_sources():
    with pytest.raises(URDFError, match="no such file"):
        Robot.from_urdf("/nonexistent/robot.urdf")
    with pytest.raises(URDFError, match="malformed XML"):
        Robot.from_urdf("<robot name='x'><link name='a'></robot>")


def test_mimic_leader_not_moving_is_refused():
    """A follower of a fixed joint: refused whether or not the followers are followed."""
    text = ('<robot name="m"><link name="a"/><link name="b"/><link name="c"/>'
            '<joint name="fix" type="fixed"><parent link="a"/><child link="b"/></joint>'
            '<joint name="f" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="fix"/></joint></robot>')
    for mimic in (True, False):
        with pytest.raises(URDFError, match="fix"):
            Robot.from_urdf(text, mimic=mimic)


def test_synthetic_urdf_text_and_bytes_load_the_same():
    text = random_tree_urdf(3)
    a, b = Robot.from_urdf(text), Robot.from_urdf(text.encode())
    assert a.joint_names == b.joint_names and a.frame_names == b.frame_names
