"""roboticstoolbox-python's conventions and pitfalls (docs/peers.md, "roboticstoolbox"),
one probe each."""

import contextlib
import io
import warnings

import numpy as np
from peer_probes import PROBES, agrees_with_pinocchio, need, rot_z


def _robot(name):
    rtb = need("roboticstoolbox")
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        return rtb.Robot.URDF(str(PROBES / name))


def test_jacob0_is_the_link_origin_in_base_axes():
    robot = _robot("one_hinge.urdf")
    J = robot.jacob0(np.array([0.3]), end="tip")
    # v of the tip's origin = z x r with r = R(0.3) (0.5, 0, 0); w = z, in base axes.
    r = rot_z(0.3) @ [0.5, 0, 0]
    np.testing.assert_allclose(J[:, 0], np.concatenate([np.cross([0, 0, 1], r), [0, 0, 1]]), atol=1e-15)


def test_jacob0_has_a_column_per_joint_on_the_path_only():
    robot = _robot("mimic_chain.urdf")
    assert robot.n == 3  # mimic followers are joints of their own
    assert robot.jacob0(np.zeros(3), end="l2").shape == (6, 2)


def test_link_jindex_maps_the_joint_name_to_its_q_column():
    robot = _robot("mimic_chain.urdf")
    assert {link._joint_name: link.jindex for link in robot.links if link.isjoint} == {"j1": 0, "j2": 1, "j3": 2}


def test_adapter_agrees_with_pinocchio_fk_and_every_jacobian():
    need("roboticstoolbox")
    fk, jac = agrees_with_pinocchio("roboticstoolbox")
    assert fk < 1e-10 and jac < 1e-9
