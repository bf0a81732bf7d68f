"""kinpy's conventions and pitfalls (docs/peers.md, "kinpy"), one probe each."""

import numpy as np
import pytest
from peer_probes import PROBES, agrees_with_pinocchio, need

from finite_screw.validation.adapters import Unsupported, load_adapter


def test_a_joint_without_axis_turns_about_z_not_urdfs_x():
    kinpy = need("kinpy")
    chain = kinpy.build_chain_from_urdf((PROBES / "no_axis.urdf").read_text())
    tip = chain.forward_kinematics({"hinge": np.pi / 2})["tip"]
    # URDF's default axis x carries the tip (0, 0.5, 0) to (0, 0, 0.5); about z it goes to -x.
    np.testing.assert_allclose(tip.pos, [-0.5, 0.0, 0.0], atol=1e-15)


def test_the_adapter_refuses_a_joint_without_axis():
    need("kinpy")
    with pytest.raises(Unsupported, match="without <axis>"):
        load_adapter("kinpy", PROBES / "no_axis.urdf", mimic=False)


def test_quaternions_are_scalar_first_and_continuous_is_revolute():
    kinpy = need("kinpy")
    chain = kinpy.build_chain_from_urdf((PROBES / "one_hinge.urdf").read_text())
    t = chain.forward_kinematics({"hinge": 0.4})["arm"]
    np.testing.assert_allclose(t.rot, [np.cos(0.2), 0.0, 0.0, np.sin(0.2)], atol=1e-15)
    text = (PROBES / "one_hinge.urdf").read_text().replace('type="revolute"', 'type="continuous"')
    joint = kinpy.build_chain_from_urdf(text).find_frame("arm_frame").joint
    assert joint.joint_type == "revolute"


def test_mimic_followers_are_independent_parameters():
    kinpy = need("kinpy")
    chain = kinpy.build_chain_from_urdf((PROBES / "mimic_chain.urdf").read_text())
    assert chain.get_joint_parameter_names() == ["j1", "j2", "j3"]


def test_adapter_agrees_with_pinocchio_fk_and_every_jacobian():
    need("kinpy")
    fk, jac = agrees_with_pinocchio("kinpy")
    assert fk < 1e-10 and jac < 1e-9


# Load failures (validation/defects_load.py): kinpy's vendored urdf_parser_py is pytorch-kinematics',
# and tests/test_peer_load_failures.py probes both.
