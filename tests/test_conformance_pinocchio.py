"""Robot models from URDF against Pinocchio (issue #3): FK of every link and
the frame Jacobians in Pinocchio's three references, joints matched by name.

Pinocchio is the reference: ``buildModelFromXML`` on the same URDF text,
``framesForwardKinematics`` / ``data.oMf[getFrameId(link, BODY)]`` for poses,
``computeFrameJacobian`` (WORLD, LOCAL, LOCAL_WORLD_ALIGNED) for Jacobians.
Our q is translated by ``robot_utils.PinReference`` (continuous joints to
(cos, sin), free-flyer ``[x y z qx qy qz qw]`` as is, mimic followers absent)
and Pinocchio's columns are put back in our order by joint name.

What Pinocchio 4.1 does with mimic joints (checked here, not assumed):
built with ``mimic=True`` a follower is a ``JointModelMimic`` with nq = nv = 0
whose ``idx_v`` is its leader's, and its motion, times the multiplier, is
added into the leader's Jacobian column. It refuses (ValueError) a follower
that its depth-first order (siblings by name) meets before the leader:
romeo and talos_full_v2(_box) (see ``test_pinocchio_refuses_mimic``), and
mimics of mimics or of continuous joints (test_synthetic_trees.py). For those
we compare with Pinocchio built with ``mimic=False``, each follower set to
``m q_leader + o`` and its column summed, times ``m``, into its leader's
(``coupling="manual"``). alex_psyonic_hands names leaders without their
prefix; Pinocchio gets the text with the prefix restored.

The default run covers DEFAULT_ROBOTS (16 configurations per regime, the
Jacobians of 10 frames of each); ``-m sweep`` every example-robot-data
robot, every frame, 3 x 24 configurations.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from finite_screw import Robot, robots

from robot_utils import (ALL_ROBOTS, DEFAULT_ROBOTS, REGIMES, PinReference, family, parallel_pairs, read_tree,
                         sample_q, some_frames)

pin = pytest.importorskip("pinocchio")

FK_TOL = 1e-10  # float64 agreement of poses (entries of the 4x4 matrices)
JAC_TOL = 1e-9  # and of Jacobian entries

#: Robots whose followers Pinocchio's mimic=True meets before their leader.
PIN_MIMIC_REFUSES = {"romeo", "talos_full_v2", "talos_full_v2_box"}


@functools.lru_cache(maxsize=None)
def tree_of(name):
    return read_tree(str(robots.urdf_path(name)))


@functools.lru_cache(maxsize=None)
def setup(name, mimic, floating_base=False, coupling="pin"):
    path = str(robots.urdf_path(name))
    robot = Robot.from_urdf(path, mimic=mimic, floating_base=floating_base)
    return robot, PinReference(robot, path, mimic=mimic, floating_base=floating_base, coupling=coupling)


def has_followers(name) -> bool:
    return bool(tree_of(name).followers())


def variants(name):
    """(mimic, coupling) pairs worth running for a robot."""
    if not has_followers(name):
        return [(True, "pin")]  # mimic=True and False build the same model
    out = [(False, "pin"), (True, "manual")]
    if name not in PIN_MIMIC_REFUSES:
        out.append((True, "pin"))
    return out


def configs(name, robot, regime, n, seed=0):
    rng = np.random.default_rng([seed, REGIMES.index(regime), len(name)])
    return sample_q(robot, n, rng, regime, tree_of(name))


def compare(robot, ref, Q, frames=None):
    """Worst |ours - Pinocchio| of the poses of every link and of the Jacobians of ``frames``."""
    T, T_pin = robot.forward_kinematics(Q), ref.fk(Q)
    out = {"fk": float(np.abs(T - T_pin).max()) if T.size else 0.0}
    if frames:
        J_pin = ref.jacobians(Q, frames)
        for reference in ref.REFS:
            J = np.stack([robot.jacobian(Q, f, reference) for f in frames], axis=1)
            assert J.shape == J_pin[reference].shape
            out[reference] = float(np.abs(J - J_pin[reference]).max()) if J.size else 0.0
    return out


def assert_agrees(worst, label):
    print(f"{label}: " + " ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert worst["fk"] <= FK_TOL, (label, worst)
    for k, v in worst.items():
        if k != "fk":
            assert v <= JAC_TOL, (label, k, worst)


DEFAULT_CASES = [(n, m, c) for n in DEFAULT_ROBOTS for m, c in variants(n)]


def case_id(case):
    name, mimic, coupling = case
    return f"{name}-mimic_{coupling}" if mimic and has_followers(name) else (
        f"{name}-independent" if has_followers(name) else name)


# --------------------------------------------------------------------------
# Default run
# --------------------------------------------------------------------------


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("case", DEFAULT_CASES, ids=case_id)
def test_fk_matches_pinocchio(case, regime):
    name, mimic, coupling = case
    robot, ref = setup(name, mimic, False, coupling)
    Q = configs(name, robot, regime, 16)
    assert_agrees(compare(robot, ref, Q), f"{case_id(case)} {regime}")


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("case", DEFAULT_CASES, ids=case_id)
def test_jacobians_match_pinocchio(case, regime):
    name, mimic, coupling = case
    robot, ref = setup(name, mimic, False, coupling)
    Q = configs(name, robot, regime, 16)
    assert_agrees(compare(robot, ref, Q, some_frames(robot, 10)), f"{case_id(case)} {regime}")


@pytest.mark.parametrize("name", ["panda", "a1", "pr2"])
def test_floating_base_matches_pinocchio(name):
    """``floating_base=True`` against Pinocchio's ``JointModelFreeFlyer`` root joint."""
    robot, ref = setup(name, True, True)
    assert robot.joint_names[0] == "root_joint" and robot.joints[0].nq == 7 and robot.joints[0].nv == 6
    assert (robot.nq, robot.nv) == (ref.model.nq - sum(j.type == "continuous" for j in robot.joints), ref.model.nv)
    Q = np.concatenate([configs(name, robot, r, 8) for r in REGIMES])
    assert_agrees(compare(robot, ref, Q, some_frames(robot, 8)), f"{name} floating_base")


@pytest.mark.parametrize("name", ["panda", "pr2"])
def test_mimic_followers_have_no_coordinate(name):
    """mimic=True removes exactly the followers from q, as Pinocchio's mimic=True does;
    mimic=False keeps them as independent joints, as plain Pinocchio does."""
    followers = set(tree_of(name).followers())
    followed, _ = setup(name, True)
    free, _ = setup(name, False)
    assert set(free.joint_names) - set(followed.joint_names) == followers
    assert set(followed.mimic) == followers
    model = pin.buildModelFromUrdf(str(robots.urdf_path(name)), mimic=True)
    mimics = {model.names[i] for i in range(1, model.njoints) if model.joints[i].shortname() == "JointModelMimic"}
    assert mimics == followers
    assert model.nv == followed.nv


@pytest.mark.parametrize("name", sorted(PIN_MIMIC_REFUSES))
def test_pinocchio_refuses_mimic(name):
    """Why these robots use coupling="manual": Pinocchio 4.1 refuses their mimic
    tags (a follower comes before its leader in its depth-first order)."""
    path = str(robots.urdf_path(name))
    with pytest.raises(ValueError, match="mimic"):
        pin.buildModelFromUrdf(path, mimic=True)
    order = list(pin.buildModelFromUrdf(path).names)
    tree = tree_of(name)
    assert any(order.index(f) < order.index(tree.resolved_mimic(f)[0]) for f in tree.followers())


def test_frames_are_pinocchio_bodies():
    """Our frames are exactly Pinocchio's BODY frames (one per URDF link)."""
    for name in DEFAULT_ROBOTS:
        robot, ref = setup(name, True)
        bodies = {f.name for f in ref.model.frames if f.type == pin.FrameType.BODY}
        assert bodies == set(robot.frame_names), name


@pytest.mark.parametrize("name", ["ur5", "a1"])
def test_special_regime_reaches_composite_half_turns(name):
    """The "special" configurations really contain composite half-turns: two
    parallel joints whose sum is pi, so the child link below them is turned by
    exactly pi relative to the link above them (measured with Pinocchio)."""
    robot, ref = setup(name, True)
    tree = tree_of(name)
    pairs = parallel_pairs(robot, tree)
    assert pairs
    Q = configs(name, robot, "special", 16)
    T = ref.fk(Q)
    idx = {f: i for i, f in enumerate(robot.frame_names)}
    reached = 0
    for a, b, _ in pairs:
        above, below = tree.by_name[a].parent, tree.by_name[b].child
        R = np.swapaxes(T[:, idx[above], :3, :3], -1, -2) @ T[:, idx[below], :3, :3]
        # The rotation of the origins between them is fixed; remove it to get the joints' share.
        R0 = ref.fk(np.zeros((1, robot.nq)))[0]
        R0 = R0[idx[above], :3, :3].T @ R0[idx[below], :3, :3]
        R_joints = R @ R0.T
        cos = (np.trace(R_joints, axis1=-2, axis2=-1) - 1) / 2
        reached += int(np.sum(np.abs(cos + 1) < 1e-12))
    assert reached >= 2


# --------------------------------------------------------------------------
# Sweep: every example-robot-data robot
# --------------------------------------------------------------------------

SWEEP_CONFIGS = 24


@pytest.mark.sweep
@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_sweep_matches_pinocchio(name):
    """FK of every link and the Jacobians of every frame, all three references,
    every mimic variant, uniform + special + near-identity configurations."""
    for mimic, coupling in variants(name):
        robot, ref = setup(name, mimic, False, coupling)
        Q = np.concatenate([configs(name, robot, r, SWEEP_CONFIGS, seed=1) for r in REGIMES])
        assert_agrees(compare(robot, ref, Q, list(robot.frame_names)),
                      f"{name} [{family(name)}] {case_id((name, mimic, coupling))}")
    setup.cache_clear()


@pytest.mark.sweep
@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_sweep_floating_base_matches_pinocchio(name):
    coupling = "manual" if name in PIN_MIMIC_REFUSES else "pin"
    robot, ref = setup(name, True, True, coupling)
    Q = np.concatenate([configs(name, robot, r, 8, seed=2) for r in REGIMES])
    assert_agrees(compare(robot, ref, Q, some_frames(robot, 12)), f"{name} [{family(name)}] floating_base")
    setup.cache_clear()
