"""ikpy's conventions and pitfalls (docs/peers.md, "ikpy"), one probe each."""

import numpy as np
import pytest
from peer_probes import PROBES, agrees_with_pinocchio, need, rot_z


def test_the_default_root_is_base_link():
    need("ikpy")
    from ikpy.chain import Chain

    with pytest.raises(ValueError, match="base_link"):
        Chain.from_urdf_file(str(PROBES / "one_hinge.urdf"))


def test_links_are_the_urdf_joints_after_an_origin_link():
    need("ikpy")
    from ikpy.chain import Chain

    chain = Chain.from_urdf_file(str(PROBES / "one_hinge.urdf"), base_elements=["base"], symbolic=False)
    assert [link.name for link in chain.links] == ["Base link", "hinge", "tip_joint"]
    poses = chain.forward_kinematics([0.0, 0.3, 0.0], full_kinematics=True)
    # index 2 is the tip: 0.1 up, then the arm turned by 0.3 about z (Rodrigues).
    np.testing.assert_allclose(poses[2][:3, 3], [0, 0, 0.1] + rot_z(0.3) @ [0.5, 0, 0], atol=1e-15)


def test_a_value_is_needed_for_every_link_fixed_ones_too():
    need("ikpy")
    from ikpy.chain import Chain

    chain = Chain.from_urdf_file(str(PROBES / "one_hinge.urdf"), base_elements=["base"], symbolic=False)
    with pytest.raises(ValueError, match="links"):
        chain.forward_kinematics([0.3])


def test_adapter_agrees_with_pinocchio_fk():
    need("ikpy")
    fk, _ = agrees_with_pinocchio("ikpy")
    assert fk < 1e-10
