"""The closure Jacobian's rate and loop-closed accelerations, against central differences
of the closure Jacobian and of assembled motions (docs/mechanisms.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.closures import (Closure, assemble, closed_loop_acceleration, closed_loop_jacobian,
                                   closure_jacobian, closure_jacobian_time_variation, integrate)
from finite_screw.io.equality import read_mjcf_actuated, read_mjcf_closures

MECH = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"
NAMES = ("fourbar", "bennett", "delta", "delta_tree", "prs3", "stewart")
FRAMES = {"fourbar": "coupler", "bennett": "link2", "delta": "platform", "delta_tree": "platform",
          "prs3": "platform", "stewart": "platform"}


def load(name):
    path = MECH / f"{name}.xml"
    robot = Robot.from_file(path)
    return robot, read_mjcf_closures(path, robot), read_mjcf_actuated(path, robot)


@pytest.mark.parametrize("name", NAMES)
def test_closure_jacobian_rate_matches_differences(name):
    robot, closures, hold = load(name)
    rng = np.random.default_rng(3)
    q = assemble(robot, closures, integrate(robot, robot.neutral, 0.03 * rng.normal(size=robot.nv)), hold=hold).q
    v = rng.normal(size=robot.nv)
    Jd = closure_jacobian_time_variation(robot, closures, q, v)
    h = 1e-6
    fd = (closure_jacobian(robot, closures, integrate(robot, q, h * v))
          - closure_jacobian(robot, closures, integrate(robot, q, -h * v))) / (2 * h)
    np.testing.assert_allclose(Jd, fd, atol=1e-6 * max(1.0, np.abs(Jd).max()))


@pytest.mark.parametrize("joint_type", ["revolute", "prismatic", "universal", "fixed"])
def test_loop_joint_rates_match_differences(joint_type):
    robot, closures, _ = load("bennett")
    xml = (MECH / "bennett.xml").read_text()
    xml = "\n".join(line for line in xml.splitlines() if 'name="j4"' not in line and "<weld" not in line)
    robot = Robot.from_mjcf(xml)
    T0 = robot.forward_kinematics(robot.neutral, ["link4"])[0]
    loop = Closure("j4", "joint", "link4", "world", np.eye(4), T0, joint_type=joint_type)
    rng = np.random.default_rng(4)
    q = robot.neutral + 0.02 * rng.normal(size=robot.nq)
    if joint_type in ("prismatic", "fixed"):  # their rotation rows' rate is given at assembled poses
        q = assemble(robot, [loop], q, hold=()).q
    v = rng.normal(size=robot.nv)
    Jd = closure_jacobian_time_variation(robot, [loop], q, v)
    h = 1e-6
    fd = (closure_jacobian(robot, [loop], integrate(robot, q, h * v))
          - closure_jacobian(robot, [loop], integrate(robot, q, -h * v))) / (2 * h)
    np.testing.assert_allclose(Jd, fd, atol=1e-7)


def _assembled_path(robot, closures, hold, q0, vh, ah, t):
    held = [j for j in robot.joints if j.name in hold]
    q = q0.copy()
    for k, j in enumerate(held):
        q[j.q_index] = q0[j.q_index] + vh[k] * t + 0.5 * ah[k] * t * t
    res = assemble(robot, closures, q, hold=hold, tol=1e-14)
    assert res.error < 1e-13
    return res.q


@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_acceleration_matches_assembled_motion(name):
    """The frame origin's acceleration (classical, world axes) against the second
    difference of its positions along an assembled motion, Richardson-extrapolated."""
    robot, closures, hold = load(name)
    frame = FRAMES[name]
    rng = np.random.default_rng(5)
    q0 = robot.neutral
    nh = len(hold)
    vh, ah = rng.normal(size=nh), rng.normal(size=nh)
    if name in ("prs3", "stewart"):  # lengths: keep the motion small beside the legs
        vh, ah = 0.1 * vh, 0.1 * ah
    out = closed_loop_acceleration(robot, closures, q0, vh, ah, frame, "local_world_aligned", hold=hold,
                                   classical=True)
    assert not out.singular
    J_cl = closed_loop_jacobian(robot, closures, q0, frame, "local_world_aligned", hold=hold).jacobian
    np.testing.assert_allclose(out.velocity, J_cl @ vh, atol=1e-12)

    def second_difference(h):
        p = [robot.forward_kinematics(_assembled_path(robot, closures, hold, q0, vh, ah, s * h), [frame])[0, :3, 3]
             for s in (-1, 0, 1)]
        return (p[0] - 2 * p[1] + p[2]) / h ** 2

    h = 2e-3
    fd = (4 * second_difference(h / 2) - second_difference(h)) / 3
    np.testing.assert_allclose(out.acceleration[:3], fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    # The angular acceleration: the rate of the loop-closed angular velocity along the motion.
    w = []
    for s in (-1, 1):
        t = s * 1e-5
        qt = _assembled_path(robot, closures, hold, q0, vh, ah, t)
        Jt = closed_loop_jacobian(robot, closures, qt, frame, "local_world_aligned", hold=hold).jacobian
        w.append(Jt[3:] @ (vh + t * ah))
    np.testing.assert_allclose(out.acceleration[3:], (w[1] - w[0]) / 2e-5, atol=1e-6 * max(1.0, np.abs(w[0]).max()))
