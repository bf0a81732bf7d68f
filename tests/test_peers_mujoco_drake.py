"""MuJoCo and Drake as peers: each agrees with Pinocchio and finite-screw, joint by joint.

The references are the other float64 systems (Pinocchio, and for the joint
kinds Pinocchio gets wrong, each other): a planar joint about y, a floating
joint with an origin, a continuous joint on an unaligned axis, MJCF ball and
free joints, mimic followers, and the nv = 0 model MuJoCo crashes on.
"""

from __future__ import annotations

import numpy as np
import pytest

from finite_screw import robots
from finite_screw.validation import harness
from finite_screw.validation.adapters import load_adapter

pytest.importorskip("mujoco")
pytest.importorskip("pydrake")

FLOAT64 = ("pinocchio", "mujoco", "drake")

# world -> floating (with an origin) -> planar -> continuous (unaligned axis) -> fixed.
FLOAT_PLANAR = """<?xml version="1.0"?>
<robot name="float_planar">
  <link name="world"/>
  <link name="base"/><link name="slider"/><link name="arm"/><link name="tip"/>
  <joint name="free" type="floating">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.2 0.1 -0.3"/>
  </joint>
  <joint name="plane" type="planar">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0.0 0.3 0.1" rpy="0 0 0.4"/><axis xyz="AXIS"/>
  </joint>
  <joint name="spin" type="continuous">
    <parent link="slider"/><child link="arm"/>
    <origin xyz="0.5 0 0" rpy="0.3 0 0"/><axis xyz="0.6 0 0.8"/>
  </joint>
  <joint name="fix" type="fixed">
    <parent link="arm"/><child link="tip"/>
    <origin xyz="0.2 0.1 0" rpy="0 0.5 0"/>
  </joint>
</robot>
"""

# MJCF: a free joint, a ball joint, a hinge and a slide; no masses (kinematics only).
SMALL_MJCF = """<mujoco model="small">
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <freejoint name="root"/>
      <body name="upper" pos="0.1 0 0.2" euler="0.3 0 0">
        <joint name="shoulder" type="ball"/>
        <body name="lower" pos="0 0 0.4">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-2 2"/>
          <body name="hand" pos="0 0.1 0.3" quat="0.9 0.1 0.3 0.2">
            <joint name="wrist_slide" type="slide" axis="1 0 0" range="-0.1 0.1"/>
            <body name="finger" pos="0.05 0 0.05"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("peers")
    out = {}
    for name, axis in (("float_planar_z", "0 0 1"), ("float_planar_y", "0 1 0")):
        out[name] = d / f"{name}.urdf"
        out[name].write_text(FLOAT_PLANAR.replace("AXIS", axis))
    out["small"] = d / "small.xml"
    out["small"].write_text(SMALL_MJCF)
    return {k: str(v) for k, v in out.items()}


def _by(result):
    return {(r.robot, r.a, r.b, r.quantity, r.mimic): r for r in result.records}


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_real_robots_agree_across_every_float64_pair(robot):
    result = harness.run_validation(robot, configs=6, peers=FLOAT64, mimic="independent")
    assert not result.load_failures and not result.skipped
    pairs = {(r.a, r.b) for r in result.records}
    assert len(pairs) == 6  # every pair of four systems
    for r in result.records:
        assert r.tolerance == (1e-10 if r.quantity.startswith("fk") else 1e-9)
        assert r.max_error < 1e-13, r  # measured ~1e-15
    assert result.ok


def test_floating_planar_continuous_agree(files):
    """Floating joint with an origin, planar about z, continuous on an unaligned axis."""
    result = harness.run_validation([files["float_planar_z"]], configs=12, peers=FLOAT64,
                                    mimic="independent")
    assert not result.load_failures
    quantities = {r.quantity for r in result.records if {r.a, r.b} == {"mujoco", "drake"}}
    assert len(quantities) == 5  # FK (2) and all three Jacobians
    bad = [r for r in result.records if r.max_error > 1e-13]
    assert not bad, bad


def test_pinocchio_is_outvoted_on_a_planar_joint_about_y(files):
    """Pinocchio's planar joint ignores <axis>: finite-screw, MuJoCo and Drake agree on
    the plane normal to y, and the majority names Pinocchio."""
    result = harness.run_validation([files["float_planar_y"]], configs=12, peers=FLOAT64,
                                    mimic="independent")
    by = _by(result)
    for peer in ("mujoco", "drake"):
        assert by["float_planar_y", "finite-screw", peer, "fk_position", "independent"].agrees
        assert by["float_planar_y", "finite-screw", peer, "jacobian_local", "independent"].agrees
    r = by["float_planar_y", "finite-screw", "pinocchio", "fk_position", "independent"]
    assert not r.agrees and r.outlier == "pinocchio"
    assert set(result.outliers()) == {"pinocchio"} and not result.ok


def test_mjcf_is_read_natively_by_mujoco(files):
    """Ball and free joints (q order w x y z in MuJoCo), no masses in the file."""
    mj = load_adapter("mujoco", files["small"], mimic=False)
    assert dict(zip(mj.joint_names, mj.joint_types)) == {
        "root": "floating", "shoulder": "ball", "elbow": "revolute", "wrist_slide": "prismatic"}
    result = harness.run_validation([files["small"]], configs=12, peers=("mujoco", "pinocchio",
                                                                        "drake"))
    assert {s.system for s in result.skipped} == {"pinocchio", "drake"}  # URDF only
    recs = result.pair("finite-screw", "mujoco")
    assert len(recs) == 5 and all(r.max_error < 1e-13 for r in recs), recs


def test_hector_quadrotor_nv0_does_not_crash_mujoco():
    """mj_jacBody segfaults on nv = 0: the adapter never calls it there."""
    mj = load_adapter("mujoco", robots.urdf_path("hector_quadrotor"), mimic=False)
    assert mj.model.nv == 0
    J = mj.jacobian(np.zeros((3, 0)), mj.frame_names[-1], "world")
    assert J.shape == (3, 6, 0)
    result = harness.run_validation("hector_quadrotor", configs=3, peers=("mujoco",))
    assert {r.quantity for r in result.pair("finite-screw", "mujoco")} >= {"fk_position",
                                                                          "jacobian_world"}


def test_followed_mode_skips_systems_that_cannot_follow():
    result = harness.run_validation("panda", configs=4, peers=FLOAT64, mimic="followed")
    skipped = {s.system: s.reason for s in result.skipped}
    assert set(skipped) == {"mujoco", "drake"}
    assert all("mimic" in why for why in skipped.values())
    assert {(r.a, r.b) for r in result.records} == {("finite-screw", "pinocchio")}


def test_mujoco_keeps_every_link_and_drake_welds_the_root():
    path = robots.urdf_path("panda")
    fs = load_adapter("finite-screw", path, mimic=False)
    mj = load_adapter("mujoco", path, mimic=False, joint_names=fs.joint_names)
    dr = load_adapter("drake", path, mimic=False, joint_names=fs.joint_names)
    assert set(fs.frame_names) <= set(mj.frame_names)  # fixed links not fused away
    assert set(fs.frame_names) <= set(dr.frame_names)
    assert dr.plant.num_positions() == fs.nq  # no floating base added by Drake
    T = dr.fk(np.zeros((1, fs.nq)), [fs.frame_names[0]])
    assert np.allclose(T[0, 0], np.eye(4))


AXIS_URDF = """<?xml version="1.0"?>
<robot name="NAME">
  <link name="base"/><link name="a"/><link name="b"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0.1 0 0.2" rpy="0 0.3 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="a"/><child link="b"/>
    <origin xyz="0 0.4 0" rpy="0.2 0 0"/>AXIS
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def test_a_missing_axis_is_1_0_0_in_every_system(tmp_path):
    path = tmp_path / "no_axis.urdf"
    path.write_text(AXIS_URDF.replace("NAME", "no_axis").replace("AXIS", ""))
    result = harness.run_validation([str(path)], configs=8, peers=FLOAT64)
    assert not result.load_failures
    assert len({(r.a, r.b) for r in result.records}) == 6
    assert all(r.max_error < 1e-13 for r in result.records)


def test_an_empty_axis_is_a_fault_of_pinocchio_without_a_vote(tmp_path):
    """Pinocchio 4.1 reads <axis/> as a zero axis and returns cos(q) I as a rotation:
    attributed to it by the rigidity check (only Drake is left beside it: finite-screw
    and MuJoCo refuse the file, so there is no majority to vote)."""
    path = tmp_path / "empty_axis.urdf"
    path.write_text(AXIS_URDF.replace("NAME", "empty_axis").replace("AXIS", "<axis/>"))
    result = harness.run_validation([str(path)], configs=8, peers=FLOAT64)
    stages = {f.system: f.stage for f in result.load_failures}
    assert stages == {"finite-screw": "load", "mujoco": "load", "pinocchio": "fault"}
    (fault,) = result.faults()
    assert "not a rigid transform" in fault.error
    assert "faults" in result.verdicts()["pinocchio"] and not result.ok
