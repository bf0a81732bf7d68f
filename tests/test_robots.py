"""Robot models from URDF (issue #3), without Pinocchio.

References: the URDF's structure as ``robot_utils.read_tree`` reads it
(ElementTree, no finite_screw code), every pose as a plain product of 4x4
matrices (``reference_fk``), the homogeneous finite screw turned into a
matrix by the homogeneous form's formula (docs/conventions.md, Half-turns and the homogeneous form) written out here, and central differences
of ``forward_kinematics`` for every velocity quantity (``fd_jacobians``:
WORLD vee(dT T^-1), LOCAL vee(T^-1 dT), LOCAL_WORLD_ALIGNED (dp, vee(dR R^T));
step and tolerance justified at ``robot_utils.FD_RTOL``).
"""

from __future__ import annotations

import numpy as np
import pytest

from finite_screw import FiniteScrew, Robot, robots
from finite_screw.errors import URDFError

from robot_utils import (ALL_ROBOTS, FD_RTOL, REGIMES, fd_jacobians, fd_pose_velocity, neutral_q,
                         read_tree, reference_fk, sample_q, skew, some_frames, urdf_text)

FK_TOL = 1e-10
LOAD_DEFAULT = ("panda", "ur5", "kinova", "a1", "pr2", "talos_left_arm", "alex_psyonic_hands", "romeo", "tiago")


def load(name, **kw):
    return Robot.from_urdf(robots.urdf_path(name), **kw)


def depth_first(tree):
    """Links depth-first from the root, children in file order."""
    order, stack = [], [tree.root]
    while stack:
        link = stack.pop()
        order.append(link)
        stack.extend(reversed([j.child for j in tree.children[link]]))
    return order


NQ = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 7, "planar": 3}
NV = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 6, "planar": 3}


def check_structure(name, text):
    tree = read_tree(text)
    followers = set(tree.followers())
    links = depth_first(tree)
    for mimic in (False, True):
        robot = Robot.from_urdf(text, mimic=mimic)
        assert robot.frame_names == tuple(links)
        expected = [tree.by_child[l].name for l in links[1:]
                    if tree.by_child[l].type != "fixed" and not (mimic and tree.by_child[l].name in followers)]
        assert robot.joint_names == tuple(expected)
        types = [tree.by_name[n].type for n in expected]
        assert robot.joint_types == tuple(types)
        assert robot.nq == sum(NQ[t] for t in types) and robot.nv == sum(NV[t] for t in types)
        assert set(robot.mimic) == (followers if mimic else set())
        for link in links[1:]:
            assert robot.tree[link] == (tree.by_child[link].parent, tree.by_child[link].name)
        assert robot.tree[tree.root] == (None, None)


@pytest.mark.parametrize("name", LOAD_DEFAULT)
def test_example_robot_data_loads(name):
    """Loads, with frames, joints (depth-first, children in file order), q and
    v sizes and the tree as the URDF states them, mimic on and off."""
    with pytest.warns() if name == "alex_psyonic_hands" else _no_warning():
        check_structure(name, urdf_text(name))


@pytest.mark.sweep
@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_sweep_example_robot_data_loads(name):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # alex's prefix repair warns; test_urdf.py checks that
        check_structure(name, urdf_text(name))


def test_sweep_covers_68_robots():
    assert len(ALL_ROBOTS) == 68 and "ur3_empty" not in ALL_ROBOTS


def test_ur3_urdf_is_refused():
    path = robots.urdf_path("ur3_empty")
    assert path.name == "ur3.urdf" and path.parent.parent.name == "ur_description"
    with pytest.raises(URDFError, match="ur3.urdf"):
        Robot.from_urdf(path)


class _no_warning:
    def __enter__(self):
        import warnings

        self._cm = warnings.catch_warnings()
        self._cm.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


# --------------------------------------------------------------------------
# Poses
# --------------------------------------------------------------------------

FK_ROBOTS = ("panda", "ur5", "kinova", "a1", "pr2", "talos_left_arm", "romeo")


def configs(name, robot, regime, n=8, seed=0):
    rng = np.random.default_rng([seed, REGIMES.index(regime), len(name)])
    return sample_q(robot, n, rng, regime, read_tree(urdf_text(name)))


@pytest.mark.parametrize("floating_base", [False, True], ids=["fixed_base", "floating_base"])
@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("name", FK_ROBOTS)
def test_fk_is_the_product_of_joint_transforms(name, regime, floating_base):
    """Every link's pose equals origin @ motion multiplied down the tree (4x4,
    Rodrigues), with mimic followers at m q_leader + o from the URDF's tags."""
    robot = load(name, floating_base=floating_base)
    tree = read_tree(urdf_text(name))
    Q = configs(name, robot, regime, 6)
    T = robot.forward_kinematics(Q)
    for n, q in enumerate(Q):
        T_ref = reference_fk(robot, tree, q, mimic=True, floating_base=floating_base)
        worst = max(np.abs(T[n, i] - T_ref[f]).max() for i, f in enumerate(robot.frame_names))
        assert worst <= FK_TOL, worst


def H_to_matrix(H):
    """docs/conventions.md, Half-turns: n2 = w^2 + |a|^2/4, R = I + (w [a] + [a]^2/2)/n2,
    p = (w b - c a + a x b / 2)/n2."""
    w, a, c, b = H[0], H[1:4], H[4], H[5:8]
    n2 = w * w + a @ a / 4
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + (w * skew(a) + skew(a) @ skew(a) / 2) / n2
    T[:3, 3] = (w * b - c * a + np.cross(a, b) / 2) / n2
    return T


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("name", ["panda", "kinova", "pr2"])
def test_finite_screws_displace_home_poses(name, regime):
    """``finite_screws(q)``: T(S_f) @ M_f is the pose of every frame, M_f the
    pose at q = 0, both from the 4x4 reference."""
    robot = load(name)
    tree = read_tree(urdf_text(name))
    Q = configs(name, robot, regime, 4)
    S = robot.finite_screws(Q)
    assert isinstance(S, FiniteScrew) and S.batch_shape == (len(Q), len(robot.frame_names))
    M = reference_fk(robot, tree, neutral_q(robot), mimic=True)
    for n, q in enumerate(Q):
        T_ref = reference_fk(robot, tree, q, mimic=True)
        for i, f in enumerate(robot.frame_names):
            assert np.abs(H_to_matrix(S.homogeneous[n, i]) @ M[f] - T_ref[f]).max() <= FK_TOL


# --------------------------------------------------------------------------
# Jacobians, velocities and joint screws against finite differences
# --------------------------------------------------------------------------

FD_ROBOTS = ("panda", "ur5", "kinova", "a1", "pr2", "talos_left_arm")
REGIMES_REF = ("world", "local", "local_world_aligned")


def assert_fd_close(J, J_fd, label):
    scale = max(1.0, float(np.abs(J_fd).max()))
    err = float(np.abs(J - J_fd).max())
    assert err <= FD_RTOL * scale, (label, err, scale)


@pytest.mark.parametrize("floating_base", [False, True], ids=["fixed_base", "floating_base"])
@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("name", FD_ROBOTS)
def test_jacobians_match_finite_differences(name, regime, floating_base):
    robot = load(name, floating_base=floating_base)
    frames = some_frames(robot, 6)
    Q = configs(name, robot, regime, 2)
    J = {r: np.stack([robot.jacobian(Q, f, r) for f in frames], axis=1) for r in REGIMES_REF}
    idx = [robot.frame_index(f) for f in frames]
    for n, q in enumerate(Q):
        fd = fd_jacobians(robot, q)
        for r in REGIMES_REF:
            assert_fd_close(J[r][n], fd[r][idx], (name, regime, r, n))


@pytest.mark.parametrize("reference", REGIMES_REF)
@pytest.mark.parametrize("name", ["panda", "pr2", "kinova"])
def test_frame_velocity_is_J_qdot_and_the_pose_derivative(name, reference):
    robot = load(name, floating_base=True)
    rng = np.random.default_rng(7)
    Q = configs(name, robot, "special", 3)
    qdot = rng.normal(size=(len(Q), robot.nv))
    frames = some_frames(robot, 4)
    for f in frames:
        V = robot.frame_velocity(Q, qdot, f, reference)
        assert V.shape == (len(Q), 6)
        J = robot.jacobian(Q, f, reference)
        np.testing.assert_allclose(V, np.einsum("nij,nj->ni", J, qdot), rtol=0, atol=1e-13)
        for n in range(len(Q)):
            V_fd = fd_pose_velocity(robot, Q[n], qdot[n])[reference][robot.frame_index(f)]
            assert_fd_close(V[n], V_fd, (name, f, reference))


@pytest.mark.parametrize("name", ["panda", "pr2", "a1"])
def test_joint_screws_are_the_world_jacobian_columns(name):
    """Without mimic, column k of a frame's WORLD Jacobian is joint k's screw
    (reordered (w; v) -> (v; w)) when joint k is above the frame, else 0."""
    robot = load(name, mimic=False, floating_base=True)
    tree = read_tree(urdf_text(name))
    Q = configs(name, robot, "special", 4)
    S = robot.joint_screws(Q)
    assert S.shape == (len(Q), robot.nv, 6)
    for f in some_frames(robot, 16):
        above = set()  # joint names on the path from f to the root
        link = f
        while link != tree.root:
            above.add(tree.by_child[link].name)
            link = tree.by_child[link].parent
        above.add("root_joint")
        cols = np.array([k for j in robot.joints for k in range(j.v_index, j.v_index + j.nv) if j.name in above])
        J = robot.jacobian(Q, f, "world")
        np.testing.assert_allclose(J[..., cols], np.swapaxes(S[..., cols, :], -1, -2)[..., [3, 4, 5, 0, 1, 2], :],
                                   rtol=0, atol=1e-12)
        others = np.setdiff1d(np.arange(robot.nv), cols)
        assert not np.any(J[..., others])


@pytest.mark.parametrize("mimic", [False, True])
@pytest.mark.parametrize("name", ["panda", "pr2"])
def test_joint_screws_match_finite_differences(name, mimic):
    """Column k's screw is the sum, over the links its velocity drives (the
    joint and, with mimic, its followers), of the link's spatial twist minus
    its parent's when q moves along direction k (spatial twists add along a
    chain, so the difference is that joint's own share)."""
    robot = load(name, mimic=mimic)
    tree = read_tree(urdf_text(name))
    Q = configs(name, robot, "uniform", 2)
    S = robot.joint_screws(Q)
    parent = {f: tree.by_child[f].parent for f in robot.frame_names if f != tree.root}
    idx = {f: i for i, f in enumerate(robot.frame_names)}
    for n, q in enumerate(Q):
        V = fd_jacobians(robot, q)["world"]  # (F, 6, nv) rows (v; w)
        for j in robot.joints:
            driven = [j.name] + ([fo for fo in tree.followers() if tree.resolved_mimic(fo)[0] == j.name] if mimic else [])
            links = [tree.by_name[d].child for d in driven]
            for k in range(j.v_index, j.v_index + j.nv):
                share = sum(V[idx[l], :, k] - V[idx[parent[l]], :, k] for l in links)
                expected = np.concatenate([share[3:], share[:3]])  # (v; w) -> (w; v)
                assert_fd_close(S[n, k], expected, (name, j.name, k))


# --------------------------------------------------------------------------
# Batch shapes
# --------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2)], ids=str)
def test_batch_shapes(shape):
    """Every method takes q of shape (..., nq) and returns (..., result); each
    element equals the references at that element's q."""
    name = "kinova"
    robot = load(name, floating_base=True)
    tree = read_tree(urdf_text(name))
    n = int(np.prod(shape, dtype=int))
    flat = configs(name, robot, "special", n)
    Q = flat.reshape(shape + (robot.nq,))
    qdot = np.random.default_rng(3).normal(size=shape + (robot.nv,))
    F, nv = len(robot.frame_names), robot.nv
    T = robot.forward_kinematics(Q)
    assert T.shape == shape + (F, 4, 4)
    assert robot.finite_screws(Q).batch_shape == shape + (F,)
    assert robot.joint_screws(Q).shape == shape + (nv, 6)
    frame = robot.frame_names[-1]
    J = {r: robot.jacobian(Q, frame, r) for r in REGIMES_REF}
    V = robot.frame_velocity(Q, qdot, frame, "local")
    assert all(Jr.shape == shape + (6, nv) for Jr in J.values()) and V.shape == shape + (6,)
    T_flat = T.reshape((n, F, 4, 4))
    J_flat = {r: Jr.reshape((n, 6, nv)) for r, Jr in J.items()}
    for k, q in enumerate(flat):
        T_ref = reference_fk(robot, tree, q, mimic=True, floating_base=True)
        assert max(np.abs(T_flat[k, i] - T_ref[f]).max() for i, f in enumerate(robot.frame_names)) <= FK_TOL
        fd = fd_jacobians(robot, q)
        for r in REGIMES_REF:
            assert_fd_close(J_flat[r][k], fd[r][-1], (shape, r, k))
    np.testing.assert_allclose(V, np.einsum("...ij,...j->...i", J["local"], qdot), rtol=0, atol=1e-13)
