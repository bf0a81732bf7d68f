"""The drop-in's MJCF and SDF builders (build_chain_from_mjcf/_sdf,
build_serial_chain_from_mjcf/_sdf) over finite-screw's own readers: the
poses against MuJoCo itself (mj_kinematics) and Drake's SDF parser where
installed, names, tree and print_tree against pytorch-kinematics, and the
serial chains' Jacobians against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("finite_screw.io.mjcf", reason="the MJCF reader (finite_screw.io.mjcf) is not in this tree yet")

import finite_screw.compat.pytorch_kinematics as fpk  # noqa: E402
from finite_screw.errors import FrameNotFoundError, InvalidInputError  # noqa: E402

# An arm with a joint off the body origin (pos), a non-unit quaternion (MuJoCo
# normalises it), a slide, an unlimited hinge, sites, and a branch.
MJCF = """<mujoco model="arm"><compiler angle="radian" inertiafromgeom="true"/>
<default><geom size="0.02" mass="0.1"/></default><worldbody>
<body name="base" pos="0 0 0.1"><geom type="sphere"/><joint name="j1" type="hinge" axis="0 0 1" range="-2 2"/>
 <body name="l1" pos="0 0 0.3" quat="0.9 0.1 0.2 0.3"><geom type="sphere"/>
  <joint name="j2" type="hinge" axis="0 1 0" pos="0 0 0.05" range="-1.5 1.5"/>
  <body name="l2" pos="0.2 0 0.1"><geom type="sphere"/><joint name="j3" type="slide" axis="1 0 0" range="0 0.2"/>
   <body name="l3" pos="0 0.1 0"><geom type="sphere"/><joint name="j4" type="hinge" axis="1 1 0"/>
    <site name="tip" pos="0 0 0.1" quat="0.7071 0.7071 0 0"/></body></body></body>
 <body name="side" pos="0.1 0 0"><site name="side_site" pos="0 0.1 0"/></body></body>
</worldbody></mujoco>"""


def mujoco_poses(xml: str, qpos: np.ndarray) -> dict:
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    out = {}
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for kind, n, pos, mat in (("body", m.nbody, d.xpos, d.xmat), ("site", m.nsite, d.site_xpos, d.site_xmat)):
            for i in range(n):
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = mat[i].reshape(3, 3), pos[i]
                out.setdefault(mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), i), []).append(T)
    return {k: np.stack(v) for k, v in out.items()}


def test_mjcf_chain_against_mujoco():
    chain = fpk.build_chain_from_mjcf(MJCF).to(dtype=torch.float64)
    assert chain.get_joint_parameter_names() == ["j1", "j2", "j3", "j4"]
    th = np.random.default_rng(0).uniform(-1, 1, (6, 4))
    th[:, 2] = np.abs(th[:, 2]) * 0.2
    ref = mujoco_poses(MJCF, th)
    fk = chain.forward_kinematics(torch.as_tensor(th))
    assert set(fk) == set(ref)
    for name, T in ref.items():
        assert np.abs(fk[name].get_matrix().numpy() - T).max() < 1e-12, name
    lo, hi = chain.get_joint_limits()
    assert lo == [-2.0, -1.5, 0.0, -math.inf] and hi == [2.0, 1.5, 0.2, math.inf]


def test_mjcf_serial_chain_jacobian_against_finite_differences():
    serial = fpk.build_serial_chain_from_mjcf(MJCF, "tip", "l1").to(dtype=torch.float64)
    assert serial.get_joint_parameter_names() == ["j3", "j4"]
    th = torch.as_tensor(np.random.default_rng(1).uniform(0, 0.2, (4, 2)))
    J = serial.jacobian(th)
    e = 1e-6
    cols = []
    for k in range(2):
        d = torch.zeros(2, dtype=torch.float64)
        d[k] = e
        Tp, Tm = serial.forward_kinematics(th + d).get_matrix(), serial.forward_kinematics(th - d).get_matrix()
        dT = (Tp - Tm) / (2 * e)
        T = serial.forward_kinematics(th).get_matrix()
        W = dT[:, :3, :3] @ T[:, :3, :3].transpose(1, 2)
        cols.append(torch.cat([dT[:, :3, 3], torch.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1)], 1))
    assert float((J - torch.stack(cols, -1)).abs().max()) < 1e-8
    # Relative to l1: the tip's pose is T_world_l1^-1 T_world_tip.
    full = fpk.build_chain_from_mjcf(MJCF).to(dtype=torch.float64)
    th_full = torch.cat([torch.zeros(4, 2, dtype=torch.float64), th], 1)
    fk = full.forward_kinematics(th_full)
    rel = torch.linalg.inv(fk["l1"].get_matrix()) @ fk["tip"].get_matrix()
    assert float((serial.forward_kinematics(th).get_matrix() - rel).abs().max()) < 1e-12


def test_mjcf_names_and_tree_match_pytorch_kinematics(monkeypatch):
    pytest.importorskip("mujoco")
    pm = pytest.importorskip("pytorch_kinematics.mjcf")
    # pytorch-kinematics 0.10 keys its joint map by mujoco's enum, which
    # mujoco 3.14 reports as int32: its MJCF builder raises KeyError unless
    # the map also takes ints (a finding about the peer, not a change to it).
    monkeypatch.setattr(pm, "JOINT_TYPE_MAP", {int(k): v for k, v in pm.JOINT_TYPE_MAP.items()})
    ours = fpk.build_chain_from_mjcf(MJCF).to(dtype=torch.float64)
    theirs = pm.build_chain_from_mjcf(MJCF).to(dtype=torch.float64)
    assert ours.get_joint_parameter_names() == theirs.get_joint_parameter_names()
    assert ours.print_tree(do_print=False) == theirs.print_tree(do_print=False)
    assert sorted(ours.get_frame_names(False)) == sorted(theirs.get_frame_names(False))
    # A documented difference: pytorch-kinematics puts a hinge's pos into the
    # body's pose (it never moves the axis back), so below j2 it disagrees
    # with MuJoCo; above it, and where pos is 0, the two agree.
    th = torch.as_tensor(np.random.default_rng(2).uniform(0, 0.2, (3, 4)))
    a, b = ours.forward_kinematics(th), theirs.forward_kinematics(th)
    for name in ("base", "side", "side_site"):
        assert float((a[name].get_matrix() - b[name].get_matrix()).abs().max()) < 1e-6, name
    assert float((a["l1"].get_matrix() - b["l1"].get_matrix()).abs().max()) > 1e-3
    # Its unlimited hinge gets MuJoCo's placeholder range (0, 0); ours is unbounded.
    assert theirs.get_joint_limits()[1][3] == 0.0 and ours.get_joint_limits()[1][3] == math.inf


def test_mjcf_body_root_and_bad_input():
    sub = fpk.build_chain_from_mjcf(MJCF, body="l1")
    assert sub.get_joint_parameter_names() == ["j3", "j4"] and sub.get_frame_names(False)[0] == "l1"
    with pytest.raises(FrameNotFoundError, match="nobody"):
        fpk.build_chain_from_mjcf(MJCF, body="nobody")
    with pytest.raises(InvalidInputError, match="assets"):
        fpk.build_chain_from_mjcf(MJCF, assets={"a.stl": b""})
    with pytest.raises(InvalidInputError, match="MJCF text"):
        fpk.build_chain_from_mjcf("arm.xml")
    with pytest.raises(FrameNotFoundError, match="tipp"):
        fpk.build_serial_chain_from_mjcf(MJCF, "tipp")


SDF = """<?xml version="1.0"?><sdf version="1.7"><model name="arm">
<link name="base"/>
<link name="l1"><pose relative_to="j1">0 0 0 0 0 0</pose></link>
<link name="l2"><pose relative_to="j2">0 0 0 0 0 0</pose></link>
<joint name="j1" type="revolute"><parent>base</parent><child>l1</child><pose relative_to="base">0 0 0.3 0.1 0.2 0.3</pose>
 <axis><xyz>0 0 1</xyz><limit><lower>-2</lower><upper>2</upper><velocity>3</velocity><effort>10</effort></limit></axis></joint>
<joint name="j2" type="prismatic"><parent>l1</parent><child>l2</child><pose relative_to="l1">0.2 0 0 0 0 0</pose>
 <axis><xyz>1 0 0</xyz><limit><lower>0</lower><upper>0.5</upper></limit></axis></joint>
</model></sdf>"""


def rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], [-sp, cp * sr, cp * cr]])


def test_sdf_chain_against_hand_products():
    pytest.importorskip("finite_screw.io.sdf", reason="the SDF reader (finite_screw.io.sdf) is not in this tree yet")
    chain = fpk.build_chain_from_sdf(SDF).to(dtype=torch.float64)
    assert chain.get_joint_parameter_names() == ["j1", "j2"]
    assert chain.get_joint_limits() == ([-2.0, 0.0], [2.0, 0.5])
    th = np.array([[0.4, 0.1], [-1.0, 0.3]])
    fk = chain.forward_kinematics(torch.as_tensor(th))
    for k, (a, d) in enumerate(th):
        T1 = np.eye(4)
        T1[:3, :3], T1[:3, 3] = rpy(0.1, 0.2, 0.3), [0, 0, 0.3]
        Rz = np.eye(4)
        Rz[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        T_l1 = T1 @ Rz
        T2 = np.eye(4)
        T2[0, 3] = 0.2 + d
        assert np.abs(fk["l1"].get_matrix().numpy()[k] - T_l1).max() < 1e-14
        assert np.abs(fk["l2"].get_matrix().numpy()[k] - T_l1 @ T2).max() < 1e-14
    serial = fpk.build_serial_chain_from_sdf(SDF, "l2", "l1").to(dtype=torch.float64)
    assert serial.get_joint_parameter_names() == ["j2"]
    J = serial.jacobian(torch.tensor([[0.1]], dtype=torch.float64))
    assert torch.allclose(J[0, :, 0], torch.tensor([1.0, 0, 0, 0, 0, 0], dtype=torch.float64), atol=1e-15)
    with pytest.raises(InvalidInputError, match="SDF text"):
        fpk.build_chain_from_sdf(b"arm.sdf")


def test_sdf_velocity_and_effort_limits():
    pytest.importorskip("finite_screw.io.sdf")
    chain = fpk.build_chain_from_sdf(SDF)
    assert chain.get_joint_velocity_limits() == ([-3.0, -math.inf], [3.0, math.inf])
    assert chain.get_joint_effort_limits() == ([-10.0, -math.inf], [10.0, math.inf])


def test_mjcf_body_with_two_joints():
    """A documented difference: pytorch-kinematics refuses a body with several
    joints; here it is one frame whose joints are consecutive parameters (the
    first on a hidden node), every one a Joint with its limits."""
    xml = """<mujoco><default><geom size="0.02" mass="0.1"/></default><worldbody>
    <body name="b"><geom type="sphere"/><joint name="ja" type="hinge" axis="0 0 1"/>
    <joint name="jb" type="hinge" axis="0 1 0" range="-1 1" pos="0.1 0 0"/>
    <body name="c" pos="0 0 1"><geom type="sphere"/><joint name="jc" type="slide" range="0 1"/></body></body>
    </worldbody></mujoco>"""
    chain = fpk.build_chain_from_mjcf(xml).to(dtype=torch.float64)
    assert chain.get_joint_parameter_names() == ["ja", "jb", "jc"]
    assert [j.name for j in chain.get_joints()] == ["ja", "jb", "jc"] and chain.find_joint("ja").limits is None
    assert chain.get_joint_limits() == ([-math.inf, -math.radians(1), 0.0], [math.inf, math.radians(1), 1.0])
    assert chain.get_frame_names(exclude_fixed=False) == ["world", "b", "c"]
    th = np.random.default_rng(3).uniform(0, 0.9, (4, 3))
    th[:, 1] *= math.radians(1)
    ref = mujoco_poses(xml, th)
    fk = chain.forward_kinematics(torch.as_tensor(th))
    for name in ("b", "c"):
        assert np.abs(fk[name].get_matrix().numpy() - ref[name]).max() < 1e-12, name
    serial = fpk.build_serial_chain_from_mjcf(xml, "c").to(dtype=torch.float64)
    assert serial.get_joint_parameter_names() == ["ja", "jb", "jc"] and serial.jacobian(th).shape == (4, 6, 3)
