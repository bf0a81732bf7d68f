"""Second-order kinematics (docs/second_order.md): J-dot, frame accelerations, kinematic Hessians.

References, none of them the code under test:

- central differences of our own first-order Jacobian / frame velocity along
  ``integrate(q, ±e v)`` (the group motion of each joint, tests/robot_utils.py);
- second differences of forward kinematics (a 4x4 pose only) along
  ``integrate(q, t v + t^2/2 a)`` for the classical acceleration;
- the identities of the screw cross product: Jacobi, antisymmetry, the 4x4
  commutator ``[X^, Y^]``; the structure equation ``d_k J_j - d_j J_k = [J_k, J_j]``
  (world) and the symmetry of ``d^2 p / dq_j dq_k`` (local_world_aligned linear rows);
- autograd of the torch first-order Jacobian;
- Pinocchio (where installed), through the translation layer of
  ``finite_screw.validation.second_order``.

Robots: panda (mimic followed and independent), pr2 (a tree with mimic
joints), talos_reduced with a free-flyer, seeded synthetic trees with every
URDF joint kind and mimic joints, and a hand-built tree with a ball joint.
Regimes: uniform, at quarter- and half-turns ("special"), near the identity.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import finite_screw as fs
from finite_screw import robots
from finite_screw.errors import FrameNotFoundError, InvalidInputError
from finite_screw.algebra import cross as bracket
from finite_screw.model import Joint, KinematicTree

from robot_utils import integrate, random_tree_urdf, sample_q, skew

REFERENCES = ("world", "local", "local_world_aligned")
FD_STEP = 1e-6


# ---------------------------------------------------------------------- robots


def _origin(xyz, rpy=(0.0, 0.0, 0.0)):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def ball_tree_robot():
    """Every model kind in one tree, including a ball joint (not expressible in URDF)."""
    def joint(name, type_, parent, child, xyz, rpy, axis=(0, 0, 1), point=None, mimic=None):
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        return Joint(name=name, type=type_, parent=parent, child=child, origin=_origin(xyz, rpy), axis=axis,
                     lower=-3.0, upper=3.0, velocity=None, effort=None, mimic=mimic,
                     point=None if point is None else np.asarray(point, float))

    joints = (
        joint("j1", "revolute", "base", "l1", (0.1, 0.0, 0.3), (0.2, 0.0, 0.1), (0, 0.3, 1)),
        joint("ball", "ball", "l1", "l2", (0.0, 0.2, 0.4), (0.0, 0.4, 0.0), point=(0.05, 0.0, 0.1)),
        joint("slide", "prismatic", "l2", "l3", (0.3, 0.0, 0.0), (0.1, 0.2, 0.3), (1, 1, 0)),
        joint("plane", "planar", "l3", "l4", (0.0, 0.1, 0.2), (0.3, 0.0, 0.2), (0.2, 0.1, 1)),
        joint("j5", "continuous", "l4", "l5", (0.2, 0.0, 0.1), (0.0, 0.0, 0.5), (1, 0, 0)),
        joint("j6", "revolute", "l1", "l6", (-0.2, 0.1, 0.0), (0.0, 0.3, 0.0), (0, 1, 0)),
        joint("fix", "fixed", "l5", "tool", (0.0, 0.0, 0.15), (0.1, 0.0, 0.0)),
    )
    links = ("base", "l1", "l2", "l3", "l4", "l5", "l6", "tool")
    return fs.Robot.from_tree(KinematicTree("ball_tree", "<test>", links, joints, "base"))


def _load(spec):
    kind, arg, kw = spec
    if kind == "registry":
        return robots.load(arg, **kw)
    if kind == "random":
        return fs.Robot.from_urdf(random_tree_urdf(arg, 9, **kw.pop("tree", {})), **kw)
    return ball_tree_robot()


ROBOTS = {
    "panda": ("registry", "panda", {}),
    "panda-independent": ("registry", "panda", {"mimic": False}),
    "pr2": ("registry", "pr2", {}),
    "talos_reduced-floating": ("registry", "talos_reduced", {"floating_base": True}),
    "tree-all-kinds": ("random", 3, {"tree": {"mimic": "any"}}),
    "tree-all-kinds-independent": ("random", 5, {"tree": {"mimic": "any"}, "mimic": False}),
    "tree-ball": ("ball", None, {}),
}
_CACHE: dict = {}


def robot_named(name):
    if name not in _CACHE:
        kind, arg, kw = ROBOTS[name]
        _CACHE[name] = _load((kind, arg, dict(kw)))
    return _CACHE[name]


def frames_of(robot, k=3):
    """The deepest frame and a couple of others (the root included: all-zero results)."""
    depth = robot.model.ancestors[robot.model.frame_node].sum(axis=1)
    order = list(np.argsort(-depth, kind="stable"))
    pick = [order[0], order[len(order) // 2], 0][:k]
    return [robot.frame_names[i] for i in dict.fromkeys(pick)]


def configurations(robot, n, regime, seed=0):
    rng = np.random.default_rng(seed)
    if any(t == "ball" for t in robot.joint_types):  # sample_q knows no ball joint
        q = np.zeros((n, robot.nq))
        for j in robot.joints:
            if j.type == "ball":
                x = rng.normal(size=(n, 4))
                q[:, j.q_slice] = x / np.linalg.norm(x, axis=1, keepdims=True)
            elif j.type == "planar":
                q[:, j.q_slice] = rng.uniform(-1, 1, (n, 3)) * [1, 1, math.pi]
            else:
                q[:, j.q_slice] = rng.uniform(-3, 3, (n, 1))
        if regime == "special":
            q[:, robot.joints[0].q_index] = math.pi
        if regime == "near_identity":
            q = np.where(np.abs(q) < 0.99, 1e-8 * q, q)
        return q, rng.normal(size=(n, robot.nv)), rng.normal(size=(n, robot.nv))
    Q = sample_q(robot, n, rng, regime)
    return Q, rng.normal(size=(n, robot.nv)), rng.normal(size=(n, robot.nv))


def fd_along(fn, robot, q, dv, e=FD_STEP):
    """Central difference of ``fn(q)`` along the group motion ``integrate(q, ±e dv)``."""
    return (fn(integrate(robot, q, e * dv)) - fn(integrate(robot, q, -e * dv))) / (2 * e)


def assert_close_fd(actual, expected, what):
    # The central difference's rounding is ~eps |J| / e ~ 1e-10 for metre-sized robots.
    scale = max(1.0, float(np.max(np.abs(expected))))
    err = float(np.max(np.abs(actual - expected)))
    assert err <= 1e-6 * scale, f"{what}: {err:.2e} (scale {scale:.1f})"


def twist_rows_to_wv(J):
    """(6, n) rows (v; w) -> (n, 6) twists (w; v)."""
    return np.concatenate([J[3:], J[:3]], axis=0).T


# ---------------------------------------------------------------------- finite differences


@pytest.mark.parametrize("regime", ["uniform", "special", "near_identity"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_jacobian_time_variation_is_the_rate_of_the_jacobian(name, regime):
    robot = robot_named(name)
    Q, V, _ = configurations(robot, 2, regime, seed=1)
    for q, v in zip(Q, V):
        for f in frames_of(robot):
            for ref in REFERENCES:
                Jd = robot.jacobian_time_variation(q, v, f, ref)
                fd = fd_along(lambda x: robot.jacobian(x, f, ref, backend="numpy"), robot, q, v)
                assert_close_fd(Jd, fd, f"{name} {f} {ref} J-dot")


@pytest.mark.parametrize("regime", ["uniform", "special"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_hessian_is_the_derivative_of_the_jacobian(name, regime):
    robot = robot_named(name)
    Q, _, _ = configurations(robot, 1, regime, seed=2)
    q = Q[0]
    for f in frames_of(robot, 2):
        for ref in REFERENCES:
            H = robot.kinematic_hessian(q, f, ref)
            assert H.shape == (6, robot.nv, robot.nv)
            for k in range(robot.nv):
                dk = np.eye(robot.nv)[k]
                fd = fd_along(lambda x: robot.jacobian(x, f, ref, backend="numpy"), robot, q, dk)
                assert_close_fd(H[:, :, k], fd, f"{name} {f} {ref} dJ/dq_{k}")


@pytest.mark.parametrize("name", list(ROBOTS))
def test_spatial_acceleration_is_the_rate_of_the_frame_velocity(name):
    robot = robot_named(name)
    Q, V, A = configurations(robot, 2, "uniform", seed=3)
    e = FD_STEP
    for q, v, a in zip(Q, V, A):
        for f in frames_of(robot):
            for ref in REFERENCES:
                acc = robot.frame_acceleration(q, v, a, f, ref)
                plus = robot.frame_velocity(integrate(robot, q, e * v), v + e * a, f, ref, backend="numpy")
                minus = robot.frame_velocity(integrate(robot, q, -e * v), v - e * a, f, ref, backend="numpy")
                fd = (plus - minus) / (2 * e)
                if ref == "local_world_aligned":
                    # Pinocchio's spatial acceleration in LWA is the local one in world axes, not
                    # d/dt (p-dot, w): the two differ by w x p-dot in the linear part.
                    V_lwa = robot.frame_velocity(q, v, f, ref)
                    fd[:3] -= np.cross(V_lwa[3:], V_lwa[:3])
                assert_close_fd(acc, fd, f"{name} {f} {ref} acceleration")


@pytest.mark.parametrize("regime", ["uniform", "special"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_classical_acceleration_is_the_second_derivative_of_a_point(name, regime):
    """FK only: the body point at the reference's origin, moved along
    integrate(q, t v + t^2/2 a), differenced twice (the angular part: the
    rate of the angular velocity, from the rotations of FK)."""
    robot = robot_named(name)
    Q, V, A = configurations(robot, 2, regime, seed=4)
    h = 1e-4
    for q, v, a in zip(Q, V, A):
        for f in frames_of(robot):
            T = {t: robot.forward_kinematics(integrate(robot, q, t * v + t * t / 2 * a), [f])[0]
                 for t in (-h, 0.0, h, -2 * h, 2 * h)}
            R0 = T[0.0][:3, :3]
            for ref in REFERENCES:
                body_point = np.zeros(3) if ref != "world" else R0.T @ -T[0.0][:3, 3]
                x = {t: M[:3, :3] @ body_point + M[:3, 3] for t, M in T.items()}
                # Fourth-order second difference: truncation ~h^4, rounding ~eps/h^2 ~ 2e-8.
                x_dd = (-x[2 * h] + 16 * x[h] - 30 * x[0.0] + 16 * x[-h] - x[-2 * h]) / (12 * h * h)
                # Angular acceleration: d/dt of w = vee(R-dot R^T), differenced once more.
                def omega(t, s=1e-5):
                    Rp = robot.forward_kinematics(integrate(robot, q, (t + s) * v + (t + s) ** 2 / 2 * a), [f])[0]
                    Rm = robot.forward_kinematics(integrate(robot, q, (t - s) * v + (t - s) ** 2 / 2 * a), [f])[0]
                    W = (Rp[:3, :3] - Rm[:3, :3]) / (2 * s) @ ((Rp[:3, :3] + Rm[:3, :3]) / 2).T
                    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2
                w_d = (omega(1e-4) - omega(-1e-4)) / 2e-4
                expected = np.concatenate([x_dd, w_d])
                if ref == "local":
                    expected = np.concatenate([R0.T @ x_dd, R0.T @ w_d])
                got = robot.frame_acceleration(q, v, a, f, ref, classical=True)
                scale = max(1.0, float(np.max(np.abs(expected))))
                assert np.max(np.abs(got - expected)) <= 1e-5 * scale, (name, f, ref, got - expected)


# ---------------------------------------------------------------------- the cross product's identities


def hat(x):
    """(w; v) -> the 4x4 matrix of the twist."""
    X = np.zeros((4, 4))
    X[:3, :3], X[:3, 3] = skew(x[:3]), x[3:]
    return X


def test_bracket_is_the_commutator_and_satisfies_jacobi():
    rng = np.random.default_rng(0)
    x, y, z = rng.normal(size=(3, 50, 6))
    for i in range(50):
        C = hat(x[i]) @ hat(y[i]) - hat(y[i]) @ hat(x[i])
        np.testing.assert_allclose(hat(bracket(x[i], y[i])), C, atol=1e-14)
    np.testing.assert_allclose(bracket(x, y), -bracket(y, x), atol=0)  # Eq. 31: antisymmetry
    jacobi = bracket(x, bracket(y, z)) + bracket(y, bracket(z, x)) + bracket(z, bracket(x, y))  # Eq. 33
    assert np.max(np.abs(jacobi)) < 1e-13
    np.testing.assert_allclose(bracket(x, 2 * y + 3 * z), 2 * bracket(x, y) + 3 * bracket(x, z), atol=1e-13)


def _same_multi_dof(robot):
    """same[j, k]: velocities j and k belong to one multi-DoF joint (their coordinates do not commute)."""
    same = np.zeros((robot.nv, robot.nv), bool)
    for j in robot.joints:
        if j.nv > 1:
            same[j.v_slice, j.v_slice] = True
    return same


@pytest.mark.parametrize("name", list(ROBOTS))
def test_hessian_structure_equation_and_symmetry(name):
    """World: d_k J_j - d_j J_k = [J_k, J_j] (the bracket from the 4x4 commutator of our
    first-order Jacobian); local: the opposite sign; local_world_aligned linear rows
    (second derivatives of the frame origin) symmetric. Pairs inside one multi-DoF
    joint are left out: its body-frame directions do not commute."""
    robot = robot_named(name)
    Q, V, _ = configurations(robot, 2, "special", seed=5)
    keep = ~_same_multi_dof(robot)
    for q, v in zip(Q, V):
        for f in frames_of(robot):
            for ref, sign in (("world", 1.0), ("local", -1.0)):
                H = robot.kinematic_hessian(q, f, ref)
                cols = twist_rows_to_wv(robot.jacobian(q, f, ref))
                for j in range(robot.nv):
                    for k in range(robot.nv):
                        if not keep[j, k]:
                            continue
                        Ck = hat(cols[k]) @ hat(cols[j]) - hat(cols[j]) @ hat(cols[k])
                        lhs = H[:, j, k] - H[:, k, j]
                        want = sign * np.concatenate([Ck[:3, 3], [Ck[2, 1], Ck[0, 2], Ck[1, 0]]])
                        assert np.max(np.abs(lhs - want)) < 1e-12, (name, f, ref, j, k)
            H = robot.kinematic_hessian(q, f, "local_world_aligned")
            lin = H[:3]
            assert np.max(np.abs((lin - np.swapaxes(lin, 1, 2))[:, keep])) < 1e-12
            # J-dot is the Hessian contracted with v, in every reference.
            for ref in REFERENCES:
                np.testing.assert_allclose(robot.kinematic_hessian(q, f, ref) @ v,
                                           robot.jacobian_time_variation(q, v, f, ref), atol=1e-12)


def test_world_hessian_is_the_bracket_of_earlier_columns():
    """The law itself on a serial chain: dc_j/dq_k = c_k x c_j for k < j, 0 for k >= j."""
    robot = robots.load("panda", mimic=False)
    q = np.random.default_rng(6).uniform(robot.lower, robot.upper)
    f = "panda_link7"
    H = robot.kinematic_hessian(q, f)
    cols = twist_rows_to_wv(robot.jacobian(q, f))
    for j in range(7):
        for k in range(7):
            want = (hat(cols[k]) @ hat(cols[j]) - hat(cols[j]) @ hat(cols[k])) if k < j else np.zeros((4, 4))
            got = hat(np.concatenate([H[3:, j, k], H[:3, j, k]]))
            assert np.max(np.abs(got - want)) < 1e-14


# ---------------------------------------------------------------------- the three evaluators


def _evaluate(obj, quantity, q, v, a, f, ref, **kw):
    if quantity == "jacobian_dot":
        return obj.jacobian_time_variation(q, v, f, ref, **kw)
    if quantity == "acceleration":
        return obj.frame_acceleration(q, v, a, f, ref, **kw)
    if quantity == "classical":
        return obj.frame_acceleration(q, v, a, f, ref, True, **kw)
    return obj.kinematic_hessian(q, f, ref, **kw)


QUANT = ("jacobian_dot", "acceleration", "classical", "hessian")


@pytest.mark.parametrize("regime", ["uniform", "special", "near_identity"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_numpy_numba_torch_agree(name, regime):
    pytest.importorskip("numba")
    torch = pytest.importorskip("torch")
    robot = robot_named(name)
    tr = robot.to_torch(dtype=torch.float64, device="cpu")
    Q, V, A = configurations(robot, 5, regime, seed=7)
    for f in frames_of(robot):
        for ref in REFERENCES:
            for quantity in QUANT:
                x = _evaluate(robot, quantity, Q, V, A, f, ref, backend="numpy")
                y = _evaluate(robot, quantity, Q, V, A, f, ref, backend="numba")
                z = _evaluate(tr, quantity, Q, V, A, f, ref).numpy()
                assert x.shape == y.shape == z.shape
                assert np.max(np.abs(x - y)) <= 1e-12, (f, ref, quantity)
                assert np.max(np.abs(x - z)) <= 1e-12, (f, ref, quantity)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("batch", [(), (4,), (2, 3)])
def test_batch_shapes_and_broadcasting(backend, batch):
    if backend == "numba":
        pytest.importorskip("numba")
    robot = robot_named("tree-all-kinds")
    n = int(np.prod(batch, dtype=int))
    Q, V, A = configurations(robot, max(n, 1), "uniform", seed=8)
    q, v, a = (x[:n].reshape(batch + x.shape[-1:]) if batch else x[0] for x in (Q, V, A))
    f = frames_of(robot)[0]
    for quantity in QUANT:
        got = _evaluate(robot, quantity, q, v, a, f, "local", backend=backend)
        one = [_evaluate(robot, quantity, qi, vi, ai, f, "local", backend=backend)
               for qi, vi, ai in zip(q.reshape(-1, robot.nq), v.reshape(-1, robot.nv), a.reshape(-1, robot.nv))]
        assert got.shape == batch + one[0].shape
        np.testing.assert_allclose(got.reshape((-1,) + one[0].shape), np.stack(one), atol=1e-13)
    # One v for a batch of q broadcasts like numpy.
    if batch:
        x = robot.jacobian_time_variation(q, v.reshape(-1, robot.nv)[0], f, backend=backend)
        y = robot.jacobian_time_variation(q, np.broadcast_to(v.reshape(-1, robot.nv)[0], v.shape), f, backend=backend)
        np.testing.assert_array_equal(x, y)


def test_numba_is_safe_from_several_threads():
    pytest.importorskip("numba")
    from concurrent.futures import ThreadPoolExecutor

    robot = robot_named("pr2")
    Q, V, A = configurations(robot, 64, "uniform", seed=9)
    f = frames_of(robot)[0]
    want = robot.frame_acceleration(Q, V, A, f, "local", backend="numpy")
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda i: robot.frame_acceleration(Q, V, A, f, "local", backend="numba"), range(8)))
    for r in results:
        assert np.max(np.abs(r - want)) <= 1e-12


# ---------------------------------------------------------------------- torch: differentiable


def test_torch_hessian_is_autograd_of_the_torch_jacobian():
    torch = pytest.importorskip("torch")
    from finite_screw.torch_backend import TorchRobot

    robot = robots.load("panda")
    tr = TorchRobot(robot, dtype=torch.float64, device="cpu", fast=False)
    q = torch.tensor(np.random.default_rng(10).uniform(robot.lower, robot.upper), dtype=torch.float64)
    for ref in REFERENCES:
        auto = torch.autograd.functional.jacobian(lambda x: tr.jacobian(x, "panda_hand", ref), q)
        H = tr.kinematic_hessian(q, "panda_hand", ref)
        assert torch.max(torch.abs(auto - H)) < 1e-12


def test_torch_second_order_is_differentiable():
    """gradcheck (central differences vs autograd) through each quantity, every kind of
    joint (the ball tree), reduced to a random weighted sum so that one backward pass
    checks every output."""
    torch = pytest.importorskip("torch")
    robot = robot_named("tree-ball")
    tr = robot.to_torch(dtype=torch.float64, device="cpu")
    Q, V, A = configurations(robot, 1, "uniform", seed=11)
    q, v, a = (torch.tensor(x[0], dtype=torch.float64, requires_grad=True) for x in (Q, V, A))
    gen = torch.Generator().manual_seed(0)
    f = "tool"
    for ref in REFERENCES:
        W6 = torch.randn(6, generator=gen, dtype=torch.float64)
        Wj = torch.randn(6, robot.nv, generator=gen, dtype=torch.float64)
        Wh = torch.randn(6, robot.nv, robot.nv, generator=gen, dtype=torch.float64)
        assert torch.autograd.gradcheck(
            lambda x, y, z: (tr.frame_acceleration(x, y, z, f, ref, True) * W6).sum(), (q, v, a))
        assert torch.autograd.gradcheck(lambda x, y: (tr.jacobian_time_variation(x, y, f, ref) * Wj).sum(), (q, v))
        assert torch.autograd.gradcheck(lambda x: (tr.kinematic_hessian(x, f, ref) * Wh).sum(), (q,))


# ---------------------------------------------------------------------- Pinocchio


PIN_CASES = [
    ("panda", {"mimic": False}, False),
    ("panda", {"mimic": True}, False),
    ("pr2", {"mimic": True}, False),
    ("talos_reduced", {"floating_base": True}, True),
]


@pytest.mark.parametrize("name,kw,floating", PIN_CASES, ids=lambda x: str(x))
def test_against_pinocchio(name, kw, floating):
    pytest.importorskip("pinocchio")
    from finite_screw.validation.second_order import PinocchioSecondOrder
    from finite_screw.validation.sampling import sample

    robot = robots.load(name, **kw)
    peer = PinocchioSecondOrder(robots.urdf_path(name), robot, floating_base=floating)
    Q = sample(list(robot.joint_types), robot.lower, robot.upper, 12, seed=3).Q  # zero, limits, half-turns
    rng = np.random.default_rng(12)
    V, A = rng.normal(size=(2, len(Q), robot.nv))
    frames = frames_of(robot)
    for n, (q, v, a) in enumerate(zip(Q, V, A)):
        theirs = peer.evaluate(q, v, a, frames)
        for (quantity, f, ref), value in theirs.items():
            mine = _evaluate(robot, {"classical_acceleration": "classical"}.get(quantity, quantity), q, v, a, f, ref)
            assert np.max(np.abs(mine - value)) <= 1e-10, (n, quantity, f, ref)


def test_against_pinocchio_synthetic_trees(tmp_path):
    """Floating and planar joints inside the tree, mimic joints followed.

    One known defect of pin 4.1 is checked rather than skipped: its LOCAL Hessian
    of a frame below a multi-DoF joint has non-zero entries for two velocities of
    that joint, where the derivative of its own LOCAL Jacobian (central
    differences along pin.integrate) is 0, as ours is. There we assert
    agreement with Pinocchio's own finite differences instead."""
    pytest.importorskip("pinocchio")
    from finite_screw.validation.second_order import PinocchioSecondOrder

    pin_defects = 0
    for seed in (1, 2):
        path = tmp_path / f"tree{seed}.urdf"
        path.write_text(random_tree_urdf(seed, 9, mimic="pin"))
        robot = fs.Robot.from_urdf(str(path))
        peer = PinocchioSecondOrder(path, robot)
        same = _same_multi_dof(robot)
        Q, V, A = configurations(robot, 3, "special", seed=seed)
        for q, v, a in zip(Q, V, A):
            for (quantity, f, ref), value in peer.evaluate(q, v, a, frames_of(robot)).items():
                mine = _evaluate(robot, {"classical_acceleration": "classical"}.get(quantity, quantity),
                                 q, v, a, f, ref)
                if quantity == "hessian" and ref == "local":
                    off = np.abs(mine - value).max(axis=0) > 1e-10
                    if off.any():
                        assert same[off].all(), (seed, f, "outside one multi-DoF joint")
                        pin_defects += 1
                        for k in np.unique(np.argwhere(off)[:, 1]):
                            fd = peer_jacobian_fd(peer, q, np.eye(robot.nv)[k], f, ref)
                            assert np.max(np.abs(mine[:, :, k] - fd)) < 1e-6, (seed, f, k)
                        continue
                assert np.max(np.abs(mine - value)) <= 1e-10, (seed, quantity, f, ref)
    assert pin_defects, "pin's LOCAL Hessian defect did not show: drop the special case"


def peer_jacobian_fd(peer, q, dv, frame, ref, e=1e-6):
    """Pinocchio's own frame Jacobian (our layout), differenced along pin.integrate(q, ±e dv)."""
    pin, m, d, E = peer.pin, peer.model, peer.data, peer.E
    qp, fid, rf = peer.q(q), peer.frame_id(frame), peer.refs[ref]
    J = [pin.computeFrameJacobian(m, d, pin.integrate(m, qp, s * e * (E @ dv)), fid, rf) @ E for s in (1, -1)]
    return (J[0] - J[1]) / (2 * e)


# ---------------------------------------------------------------------- bad input


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_bad_input_names_the_argument(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    robot = robot_named("talos_reduced-floating")
    q, v, a = robot.neutral, np.zeros(robot.nv), np.zeros(robot.nv)
    f = robot.frame_names[-1]
    with pytest.raises(InvalidInputError, match=r"^v:"):
        robot.jacobian_time_variation(q, np.zeros(robot.nv + 1), f, backend=backend)
    with pytest.raises(InvalidInputError, match=r"^a:"):
        robot.frame_acceleration(q, v, np.full(robot.nv, np.nan), f, backend=backend)
    with pytest.raises(InvalidInputError, match=r"^v:"):
        robot.frame_acceleration(q, np.full(robot.nv, np.inf), a, f, backend=backend)
    bad_q = q.copy()
    bad_q[0] = np.nan
    with pytest.raises(InvalidInputError, match=r"^q:"):
        robot.kinematic_hessian(bad_q, f, backend=backend)
    with pytest.raises(InvalidInputError, match="reference"):
        robot.kinematic_hessian(q, f, "body", backend=backend)
    with pytest.raises(FrameNotFoundError):
        robot.frame_acceleration(q, v, a, "no_such_frame", backend=backend)
    with pytest.raises(InvalidInputError, match="broadcast"):
        robot.jacobian_time_variation(np.tile(q, (3, 1)), np.zeros((4, robot.nv)), f, backend=backend)
    zero_quat = q.copy()
    zero_quat[3:7] = 0.0
    with pytest.raises(InvalidInputError, match="quaternion"):
        robot.frame_acceleration(zero_quat, v, a, f, backend=backend)
    with pytest.raises(InvalidInputError, match="backend"):
        robot.kinematic_hessian(q, f, backend="fortran")


def test_torch_bad_input_names_the_argument():
    torch = pytest.importorskip("torch")
    robot = robot_named("panda")
    tr = robot.to_torch(dtype=torch.float64, device="cpu")
    q, v = torch.zeros(robot.nq, dtype=torch.float64), torch.zeros(robot.nv, dtype=torch.float64)
    with pytest.raises(InvalidInputError, match=r"^v:"):
        tr.jacobian_time_variation(q, torch.zeros(robot.nv + 2), "panda_hand")
    with pytest.raises(InvalidInputError, match=r"^a:"):
        tr.frame_acceleration(q, v, torch.full((robot.nv,), float("nan")), "panda_hand")
    with pytest.raises(InvalidInputError, match="reference"):
        tr.kinematic_hessian(q, "panda_hand", "spatial")
    with pytest.raises(FrameNotFoundError):
        tr.kinematic_hessian(q, "nope")


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_robot_without_velocities(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    robot = fs.Robot.from_urdf('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
                               '<origin xyz="1 0 0"/><parent link="a"/><child link="b"/></joint></robot>')
    z = np.zeros((3, 0))
    assert robot.jacobian_time_variation(z, z, "b", backend=backend).shape == (3, 6, 0)
    assert robot.kinematic_hessian(z, "b", "local", backend=backend).shape == (3, 6, 0, 0)
    np.testing.assert_array_equal(robot.frame_acceleration(z, z, z, "b", classical=True, backend=backend),
                                  np.zeros((3, 6)))


@pytest.mark.parametrize("peer_name", ["mujoco", "drake"])
def test_against_mujoco_jacdot_and_drake_bias(peer_name):
    """MuJoCo's mj_jacDot and Drake's bias acceleration J-dot v, at frame origins in world
    axes: our local_world_aligned J-dot (followers independent, 1-DoF robots)."""
    pytest.importorskip("mujoco" if peer_name == "mujoco" else "pydrake")
    from finite_screw.validation.second_order import DrakeBiasAcceleration, MujocoJacobianDot
    from finite_screw.validation.sampling import sample

    robot = robots.load("pr2", mimic=False)
    Q = sample(list(robot.joint_types), robot.lower, robot.upper, 6, seed=4).Q
    V = np.random.default_rng(13).normal(size=(len(Q), robot.nv))
    frames = frames_of(robot, 2)
    if peer_name == "mujoco":
        peer = MujocoJacobianDot(robots.urdf_path("pr2"), robot)
        for f in frames:
            mine = robot.jacobian_time_variation(Q, V, f, "local_world_aligned")
            for n in range(len(Q)):
                theirs = peer.jacobian_dot(Q[n], V[n], f)
                assert theirs is not None
                assert np.max(np.abs(mine[n] - theirs)) <= 1e-10, (f, n)
    else:
        peer = DrakeBiasAcceleration(robots.urdf_path("pr2"), robot)
        for f in frames:
            mine = robot.jacobian_time_variation(Q, V, f, "local_world_aligned") @ V[..., None]
            for n in range(len(Q)):
                assert np.max(np.abs(mine[n, :, 0] - peer.bias(Q[n], V[n], f))) <= 1e-10, (f, n)
