"""A pytest fixture for projects that check their URDFs against the peers.

Enable it in a ``conftest.py``::

    pytest_plugins = ["finite_screw.validation.pytest_plugin"]

    def test_my_robot(kinematics_agree):
        kinematics_agree("my_robot.urdf")                  # vs Pinocchio
        kinematics_agree("my_robot.urdf", peers=("pinocchio", "mujoco", "drake"))
        kinematics_agree("my_robot.urdf", peers=("pinocchio", "my_fk:MyFK"))  # your own library

The fixture is :func:`validation.assert_agrees`; a failure is an
``AssertionError`` naming the worst disagreement (and the outlier, when three
or more systems vote), so pytest reports it as a test failure, not an error.
"""

from __future__ import annotations

import pytest


@pytest.fixture
def kinematics_agree():
    from .harness import assert_agrees

    return assert_agrees
