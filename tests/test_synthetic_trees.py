"""Random URDF trees (``robot_utils.random_tree_urdf``) against Pinocchio and
against an independent 4x4 construction.

The trees branch, use every joint type (revolute, continuous, prismatic,
fixed, floating, planar), axes that are not unit and point anywhere,
arbitrary rpy, coaxial joints, and names in an order that differs from the
file's and from the tree's, so only matching by name can pass. Seeded.

Pinocchio's planar joint moves in its joint frame's x-y plane whatever the
URDF axis says (q = [x, y, cos, sin]), so the trees compared with it use
axis 0 0 1; planar joints with other axes are checked against
``robot_utils.joint_motion`` (rotation about the axis by theta, translation
x u + y w in the plane, u, w the first columns of the minimal rotation e_z
-> axis) and against finite differences.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from finite_screw import Robot

from robot_utils import (FD_RTOL, REGIMES, PinReference, fd_jacobians, plane_basis, random_tree_urdf, read_tree,
                         reference_fk, rodrigues, sample_q)

pin = pytest.importorskip("pinocchio")

FK_TOL = 1e-10
JAC_TOL = 1e-9
SEEDS = range(20)
MIMIC_MODES = (None, "pin", "any")


def tree_case(seed):
    """(urdf text, mimic mode, floating_base) of tree ``seed``."""
    mode = MIMIC_MODES[seed % 3]
    return random_tree_urdf(seed, n_joints=8 + seed % 5, mimic=mode), mode, seed % 4 == 3


def configs(robot, tree, seed, n=6):
    rng = np.random.default_rng(1000 + seed)
    return np.concatenate([sample_q(robot, n, rng, r, tree) for r in REGIMES])


def assert_matches_pinocchio(robot, ref, Q, label):
    T, T_pin = robot.forward_kinematics(Q), ref.fk(Q)
    worst = {"fk": np.abs(T - T_pin).max()}
    J_pin = ref.jacobians(Q, robot.frame_names)
    for r in ref.REFS:
        J = np.stack([robot.jacobian(Q, f, r) for f in robot.frame_names], axis=1)
        worst[r] = np.abs(J - J_pin[r]).max()
    print(label, " ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert worst.pop("fk") <= FK_TOL, label
    assert max(worst.values()) <= JAC_TOL, (label, worst)


@pytest.mark.parametrize("seed", SEEDS)
def test_tree_matches_pinocchio(seed):
    """FK of every link and every frame's Jacobian in the three references,
    followers independent (mimic=False) and followed (mimic=True; Pinocchio's
    own mimic for ``"pin"`` trees, the manual coupling for ``"any"`` trees,
    whose mimics of mimics and continuous mimics Pinocchio refuses)."""
    text, mode, floating_base = tree_case(seed)
    tree = read_tree(text)
    for mimic in ([False, True] if tree.followers() else [True]):
        robot = Robot.from_urdf(text, mimic=mimic, floating_base=floating_base)
        ref = PinReference(robot, text, mimic=mimic, floating_base=floating_base,
                           coupling="pin" if mode == "pin" else "manual")
        assert_matches_pinocchio(robot, ref, configs(robot, tree, seed), f"tree {seed} mimic={mimic} {mode}")


def test_trees_cover_what_they_claim():
    """The generator's promises, so that passing the test above means something."""
    seen_types, differs, branched, chains, continuous_mimic, non_unit, coaxial = set(), 0, 0, 0, 0, 0, 0
    for seed in SEEDS:
        text, mode, floating_base = tree_case(seed)
        tree = read_tree(text)
        seen_types |= {j.type for j in tree.joints}
        branched += any(len(c) > 1 for c in tree.children.values())
        robot = Robot.from_urdf(text, mimic=False)
        model = pin.buildModelFromXML(text)
        pin_order = [n for n in model.names[1:]]
        file_order = [j.name for j in tree.joints if j.type != "fixed"]
        differs += list(robot.joint_names) != pin_order and pin_order != file_order
        for j in tree.joints:
            if j.mimic:
                leader = tree.by_name[j.mimic[0]]
                chains += leader.mimic is not None
                continuous_mimic += "continuous" in (j.type, leader.type)
        raw = [e for e in text.split("<axis xyz=\"")[1:]]
        non_unit += sum(abs(np.linalg.norm([float(v) for v in e.split('"')[0].split()]) - 1) > 1e-3 for e in raw)
        coaxial += len([1 for j in tree.joints if j.type in ("revolute", "continuous") and not np.any(j.origin[:3, :3] - np.eye(3))
                        and tree.by_child.get(j.parent) is not None
                        and abs(abs(np.dot(tree.by_child[j.parent].axis, j.axis)) - 1) < 1e-12])
    assert seen_types == {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}
    assert differs >= 10 and branched >= 15 and chains >= 1 and continuous_mimic >= 1
    assert non_unit >= 50 and coaxial >= 3


def test_pinocchio_mimic_refusals():
    """Why "any" trees use the manual coupling: Pinocchio 4.1's mimic=True
    refuses a mimic of a mimic and a mimic of (or by) a continuous joint."""
    def joint(name, parent, child, jtype, leader=None):
        mimic = f'<mimic joint="{leader}"/>' if leader else ""
        return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
                f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{mimic}</joint>')

    def chain(t1, t2, t3, leader3):
        links = "".join(f'<link name="l{i}"/>' for i in range(4))
        joints = joint("a", "l0", "l1", t1) + joint("b", "l1", "l2", t2, "a") + joint("c", "l2", "l3", t3, leader3)
        return f'<robot name="m">{links}{joints}</robot>'

    pin.buildModelFromXML(chain("revolute", "revolute", "revolute", "a"), True)  # both follow a: accepted
    for text in (chain("revolute", "revolute", "revolute", "b"), chain("continuous", "revolute", "revolute", "a"),
                 chain("revolute", "revolute", "continuous", "a")):
        with pytest.raises(ValueError):
            pin.buildModelFromXML(text, True)


@pytest.mark.parametrize("seed", range(8))
def test_reference_fk_is_pinocchio(seed):
    """The pin-free 4x4 reference of test_robots.py agrees with Pinocchio."""
    text, mode, floating_base = tree_case(seed)
    tree = read_tree(text)
    robot = Robot.from_urdf(text, mimic=True, floating_base=floating_base)
    ref = PinReference(robot, text, mimic=True, floating_base=floating_base,
                       coupling="pin" if mode == "pin" else "manual")
    Q = configs(robot, tree, seed, 3)
    T_pin = ref.fk(Q)
    for n, q in enumerate(Q):
        T = reference_fk(robot, tree, q, mimic=True, floating_base=floating_base)
        for k, f in enumerate(robot.frame_names):
            assert np.abs(T[f] - T_pin[n, k]).max() <= 1e-12


PLANAR_SEEDS = range(6)


def planar_tree(seed):
    return random_tree_urdf(500 + seed, n_joints=7, types=("planar",) * 3 + ("revolute", "prismatic", "fixed", "continuous"),
                            planar_axis_z=False)


@pytest.mark.parametrize("seed", PLANAR_SEEDS)
def test_planar_joint_with_any_axis(seed):
    """Planar joints whose normal is not z, in random trees."""
    text = planar_tree(seed)
    planars = [j for j in read_tree(text).joints if j.type == "planar"]
    assert planars and any(abs(abs(j.axis[2]) - 1) > 1e-3 for j in planars)
    check_planar(text, seed)


def test_planar_joint_axes_on_and_off_z():
    """Normals -z (where the minimal rotation is a half-turn about x), x, -2y,
    (1, 1, 1) and 3z, each on a branch of its own, rotated origins."""
    axes = ["0 0 -1", "1 0 0", "0 -2 0", "1 1 1", "0 0 3"]
    links = '<link name="base"/>' + "".join(f'<link name="sled{i}"/>' for i in range(len(axes)))
    joints = "".join(
        f'<joint name="plane{i}" type="planar"><parent link="base"/><child link="sled{i}"/>'
        f'<origin xyz="0.{i} -0.3 0.2" rpy="0.4 -{i}.1 0.7"/><axis xyz="{a}"/></joint>' for i, a in enumerate(axes))
    check_planar(f'<robot name="planes">{links}{joints}</robot>', 99)


def check_planar(text, seed):
    """FK against the 4x4 construction, the motion against what "planar"
    means whatever the in-plane basis (origin displaced within the plane by
    |(x, y)|, rotated about the normal by theta), and every Jacobian against
    finite differences."""
    tree = read_tree(text)
    planars = [j for j in tree.joints if j.type == "planar"]
    robot = Robot.from_urdf(text)
    Q = configs(robot, tree, seed, 4)
    T_all = robot.forward_kinematics(Q)
    idx = {f: i for i, f in enumerate(robot.frame_names)}
    for n, q in enumerate(Q):
        T_ref = reference_fk(robot, tree, q, mimic=True)
        for f, T in T_ref.items():
            np.testing.assert_allclose(T_all[n, idx[f]], T, rtol=0, atol=FK_TOL)
        for j in planars:
            x, y, th = q[robot.joints[robot.joint_names.index(j.name)].q_index:][:3]
            T_joint = T_all[n, idx[j.parent]] @ j.origin  # the joint frame at its home
            rel = np.linalg.inv(T_joint) @ T_all[n, idx[j.child]]
            assert abs(np.dot(rel[:3, 3], j.axis)) <= 1e-12
            assert abs(np.linalg.norm(rel[:3, 3]) - math.hypot(x, y)) <= 1e-12
            np.testing.assert_allclose(rel[:3, :3], rodrigues(j.axis, th), atol=1e-12)
            # The documented in-plane basis: the minimal rotation e_z -> axis.
            np.testing.assert_allclose(rel[:3, 3], plane_basis(j.axis) @ [x, y, 0], atol=1e-12)
    for q in Q[::3]:
        fd = fd_jacobians(robot, q)
        for r, J_fd in fd.items():
            J = np.stack([robot.jacobian(q, f, r) for f in robot.frame_names])
            scale = max(1.0, np.abs(J_fd).max())
            assert np.abs(J - J_fd).max() <= FD_RTOL * scale, r
