"""finite_screw.compat.pytorch_kinematics: the drop-in against pytorch-kinematics
itself (names, order, FK of every frame, serial-chain Jacobians), against the
float64 numpy model and finite differences, and its documented differences.

pytorch-kinematics rounds the URDF to float32 when it parses it, so the
agreement with it is checked to 1e-6 (it lands at 1e-9..5e-7 m on the
example-robot-data robots); against our float64 model the drop-in agrees
to 1e-12. The default run covers five robots; ``-m sweep`` the rest.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from functools import lru_cache

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pkk = pytest.importorskip("pytorch_kinematics")

import finite_screw.compat.pytorch_kinematics as fpk  # noqa: E402
from finite_screw import Robot, robots  # noqa: E402
from finite_screw.errors import FrameNotFoundError, InvalidInputError, JointNotFoundError, URDFError  # noqa: E402

from robot_utils import quat_matrix, rodrigues  # noqa: E402

DEFAULT = ("panda", "ur5", "kinova", "tiago", "a1")
SWEEP = tuple(n for n in robots.names() if n not in DEFAULT and n != "ur3_empty")
#: pytorch-kinematics' agreement limit: its float32 parse.
PK_TOL = 1e-6


@contextlib.contextmanager
def quiet_pk():
    """pytorch-kinematics' parser prints every attribute it does not know."""
    core = pytest.importorskip("pytorch_kinematics.urdf_parser_py.xml_reflection.core")
    saved, core.on_error = core.on_error, (lambda message: None)
    try:
        yield
    finally:
        core.on_error = saved


@lru_cache(maxsize=None)
def urdf_bytes(name) -> bytes:
    path = robots.test_urdf_path(name) if name in robots.test_urdf_names() else robots.urdf_path(name)
    with open(path, "rb") as f:
        return f.read()


@lru_cache(maxsize=None)
def pk_chain(name):
    """pytorch-kinematics' float64 chain, or None where it cannot load the URDF."""
    try:
        with quiet_pk():
            return pkk.build_chain_from_urdf(urdf_bytes(name)).to(dtype=torch.float64)
    except Exception:
        return None


@lru_cache(maxsize=None)
def our_chain(name, mimic=False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the parser's note on repaired mimic leaders
        return fpk.build_chain_from_urdf(urdf_bytes(name), mimic=mimic).to(dtype=torch.float64)


@lru_cache(maxsize=None)
def numpy_model(name, mimic=False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_urdf(urdf_bytes(name), mimic=mimic)


def end_effector(name):
    return robots.end_effector(name) or numpy_model(name).frame_names[-1]


def random_th(n, batch=16, seed=0):
    return torch.as_tensor(np.random.default_rng(seed).uniform(-math.pi, math.pi, (batch, n)))


def err(a, b) -> float:
    a = a if torch.is_tensor(a) else torch.as_tensor(np.array(a))
    b = b if torch.is_tensor(b) else torch.as_tensor(np.array(b))
    a, b = a.double(), b.double()
    return float((a - b).abs().max()) if a.numel() else 0.0


# --------------------------------------------------------------------------
# Against pytorch-kinematics
# --------------------------------------------------------------------------


def check_against_pk(name):
    theirs, ours = pk_chain(name), our_chain(name)
    if theirs is None:
        pytest.skip(f"pytorch-kinematics cannot load {name}")
    assert ours.get_joint_parameter_names() == theirs.get_joint_parameter_names()
    assert ours.n_joints == theirs.n_joints
    for exclude_fixed in (True, False):
        assert ours.get_frame_names(exclude_fixed) == theirs.get_frame_names(exclude_fixed)
    names = theirs.get_frame_names(exclude_fixed=False)
    assert torch.equal(ours.get_frame_indices(*names), theirs.get_frame_indices(*names))

    th = random_th(theirs.n_joints)
    fk_theirs, fk_ours = theirs.forward_kinematics(th), ours.forward_kinematics(th)
    assert list(fk_ours) == list(fk_theirs)
    for frame in fk_theirs:
        assert err(fk_ours[frame].get_matrix(), fk_theirs[frame].get_matrix()) < PK_TOL, frame
    some = theirs.get_frame_indices(*names[::3])
    part = ours.forward_kinematics(th, frame_indices=some)
    assert list(part) == names[::3]

    ee = end_effector(name)
    with quiet_pk():  # (its SerialChain() of a float64 chain fails: built from the text instead)
        serial_theirs = pkk.build_serial_chain_from_urdf(urdf_bytes(name), ee).to(dtype=torch.float64)
    serial_ours = fpk.SerialChain(ours, ee)
    assert serial_ours.get_joint_parameter_names() == serial_theirs.get_joint_parameter_names()
    th = random_th(serial_theirs.n_joints, seed=1)
    J_theirs, J_ours = serial_theirs.jacobian(th), serial_ours.jacobian(th)
    assert J_ours.shape == J_theirs.shape
    assert err(J_ours, J_theirs) < PK_TOL
    offset = torch.as_tensor(np.random.default_rng(2).uniform(-0.2, 0.2, (len(th), 3)))
    assert err(serial_ours.jacobian(th, locations=offset), serial_theirs.jacobian(th, locations=offset)) < PK_TOL
    assert err(serial_ours.forward_kinematics(th).get_matrix(),
               serial_theirs.forward_kinematics(th).get_matrix()) < PK_TOL


@pytest.mark.parametrize("name", DEFAULT)
def test_reproduces_pytorch_kinematics(name):
    check_against_pk(name)


@pytest.mark.sweep
@pytest.mark.parametrize("name", SWEEP)
def test_reproduces_pytorch_kinematics_sweep(name):
    check_against_pk(name)


@pytest.mark.parametrize("name", ["panda", "tiago"])
def test_non_base_root_matches_pytorch_kinematics(name):
    ee = end_effector(name)
    path = [n for n in numpy_model(name).frame_names
            if numpy_model(name).model.ancestors[numpy_model(name).frame_index(ee), numpy_model(name).frame_index(n)]]
    root = path[len(path) // 2]
    with quiet_pk():
        theirs = pkk.build_serial_chain_from_urdf(urdf_bytes(name), ee, root).to(dtype=torch.float64)
    ours = fpk.build_serial_chain_from_urdf(urdf_bytes(name), ee, root).to(dtype=torch.float64)
    assert ours.get_joint_parameter_names() == theirs.get_joint_parameter_names()
    th = random_th(theirs.n_joints)
    assert err(ours.jacobian(th), theirs.jacobian(th)) < PK_TOL
    assert err(ours.forward_kinematics(th).get_matrix(), theirs.forward_kinematics(th).get_matrix()) < PK_TOL


def test_loads_what_pytorch_kinematics_cannot():
    """Every registry URDF that finite_screw parses loads in the drop-in (the
    empty ur3.urdf is refused by both); pytorch-kinematics 0.10 fails on five."""
    refused = []
    for name in robots.names():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fpk.build_chain_from_urdf(urdf_bytes(name))
        except URDFError:
            refused.append(name)
    assert refused == ["ur3_empty"]
    for name in ("pr2", "romeo_laas_small", "hector_quadrotor"):
        assert our_chain(name).n_joints == numpy_model(name).nq


def test_float64_all_the_way_down():
    """A float64 drop-in chain equals the float64 model to 1e-12; pytorch-kinematics'
    float64 chain does not (its offsets were rounded to float32 on parsing)."""
    name = "panda"
    robot, ours, theirs = numpy_model(name), our_chain(name), pk_chain(name)
    th = random_th(ours.n_joints)
    ref = robot.forward_kinematics(th.numpy())
    fk_ours, fk_theirs = ours.forward_kinematics(th), theirs.forward_kinematics(th)
    ours_err = max(err(fk_ours[f].get_matrix(), ref[:, k]) for k, f in enumerate(robot.frame_names))
    theirs_err = max(err(fk_theirs[f].get_matrix(), ref[:, k]) for k, f in enumerate(robot.frame_names))
    assert ours_err < 1e-12
    assert theirs_err > 1e-9  # the float32 parse this module documents
    assert all(t.get_matrix().dtype == torch.float64 for t in fk_ours.values())
    # The default, like pytorch-kinematics: float32 on the CPU.
    chain32 = fpk.build_chain_from_urdf(urdf_bytes(name))
    assert chain32.dtype == torch.float32
    assert next(iter(chain32.forward_kinematics([0.0] * chain32.n_joints).values())).get_matrix().dtype == torch.float32


# --------------------------------------------------------------------------
# Against the float64 model and finite differences
# --------------------------------------------------------------------------


def chain_columns(robot, serial):
    return [robot.joint_names.index(n) for n in serial.get_joint_parameter_names()]


@pytest.mark.parametrize("name", ["panda", "tiago", "tree_all_types"])
def test_chain_fk_equals_the_model(name):
    robot, chain = numpy_model(name), our_chain(name)
    th = random_th(chain.n_joints)
    if name == "tree_all_types":  # the floating joint's quaternion: unit
        j = robot.joints[0]
        assert j.type == "floating" and chain.get_joint_parameter_names()[:7] == [
            f"{j.name}.{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
        th[:, 3:7] /= th[:, 3:7].norm(dim=1, keepdim=True)
    ref = robot.forward_kinematics(th.numpy())
    fk = chain.forward_kinematics(th)
    for k, frame in enumerate(robot.frame_names):
        assert err(fk[frame].get_matrix(), ref[:, k]) < 1e-12
    assert err(chain.forward_kinematics_tensor(th)[chain.get_frame_indices(*robot.frame_names)],
               np.swapaxes(ref, 0, 1)) < 1e-12


@pytest.mark.parametrize("name,root", [("panda", ""), ("panda", "panda_link3"), ("tiago", "torso_lift_link")])
def test_serial_chain_equals_the_model(name, root):
    """Poses relative to the root link; Jacobian rows (v; w) of the end-effector
    point, in the root's axes: R_root^T times our local_world_aligned Jacobian."""
    robot = numpy_model(name)
    ee = end_effector(name)
    serial = fpk.build_serial_chain_from_urdf(urdf_bytes(name), ee, root).to(dtype=torch.float64)
    cols = chain_columns(robot, serial)
    rng = np.random.default_rng(3)
    Q = rng.uniform(-math.pi, math.pi, (8, robot.nq))
    th = torch.as_tensor(Q[:, cols])
    T = robot.forward_kinematics(Q)
    T_root = T[:, robot.frame_index(root or robot.root)]
    T_end = T[:, robot.frame_index(ee)]
    Rt = np.swapaxes(T_root[:, :3, :3], -1, -2)
    T_rel = np.linalg.inv(T_root) @ T_end
    assert err(serial.forward_kinematics(th).get_matrix(), T_rel) < 1e-12
    J = robot.jacobian(Q, ee, "local_world_aligned")[:, :, cols]
    J_root = np.concatenate([Rt @ J[:, :3], Rt @ J[:, 3:]], axis=1)
    J_ours, T_ours = serial.jacobian(th, ret_eef_pose=True)
    assert err(J_ours, J_root) < 1e-12
    assert err(T_ours, T_rel) < 1e-12
    frames = serial.forward_kinematics(th, end_only=False)
    assert list(frames) == serial.get_frame_names(exclude_fixed=False)
    assert err(frames[ee].get_matrix(), T_rel) < 1e-12


def test_locations_are_tool_points_in_the_end_effector_frame():
    """Column k's linear rows: the finite-difference velocity of the point
    T_ee(q) @ (l, 1); the angular rows do not change."""
    name = "panda"
    serial = fpk.build_serial_chain_from_urdf(urdf_bytes(name), "panda_hand").to(dtype=torch.float64)
    th = random_th(serial.n_joints, batch=3)
    loc = torch.tensor([[0.1, -0.05, 0.2], [0.0, 0.0, 0.0], [-0.3, 0.1, 0.05]], dtype=torch.float64)

    def point(t):
        T = serial.forward_kinematics(t).get_matrix()
        return (T[:, :3, :3] @ loc[:, :, None])[..., 0] + T[:, :3, 3]

    e = 1e-6
    fd = torch.stack([(point(th + e * torch.eye(serial.n_joints)[k]) - point(th - e * torch.eye(serial.n_joints)[k]))
                      / (2 * e) for k in range(serial.n_joints)], -1)
    J = serial.jacobian(th, locations=loc)
    assert err(J[:, :3], fd) < 1e-8
    assert err(J[:, 3:], serial.jacobian(th)[:, 3:]) == 0.0
    # One offset for the whole batch, and a Transform3d tool, are the same thing.
    one = serial.jacobian(th, locations=[0.1, -0.05, 0.2])
    assert err(one[0], J[0]) < 1e-15
    tool = fpk.Transform3d(pos=loc, rot=torch.tensor([0.0, 1.0, 0.0, 0.0]), dtype=torch.float64)
    J_tool, T_tool = serial.jacobian(th, locations=tool, ret_eef_pose=True)
    assert err(J_tool, J) < 1e-15
    T = serial.forward_kinematics(th).get_matrix()
    assert err(T_tool, T @ tool.get_matrix()) < 1e-15


def test_th_as_list_array_tensor_or_dict():
    chain = our_chain("ur5")
    names = chain.get_joint_parameter_names()
    th = random_th(chain.n_joints, batch=4)
    ref = chain.forward_kinematics(th)
    ee = "tool0"

    def same(out, rows):
        return all(err(out[f].get_matrix(), ref[f].get_matrix()[rows]) < 1e-15 for f in ref)

    assert same(chain.forward_kinematics(th[0].tolist()), [0])  # a list: one configuration
    assert same(chain.forward_kinematics(th[0]), [0])  # a 1-D tensor
    assert same(chain.forward_kinematics(th.numpy()), slice(None))  # an array
    assert same(chain.forward_kinematics({n: float(th[0, k]) for k, n in enumerate(names)}), [0])
    assert same(chain.forward_kinematics({n: th[:, k] for k, n in enumerate(names)}), slice(None))
    serial = fpk.SerialChain(chain, ee)
    J = serial.jacobian(th)
    assert err(serial.jacobian({n: th[:, k] for k, n in enumerate(names)}), J) < 1e-15
    assert err(serial.jacobian(th[1].tolist())[0], J[1]) < 1e-15
    assert chain.forward_kinematics(th[0].tolist())[ee].get_matrix().shape == (1, 4, 4)


def test_mimic_joints_can_be_followed():
    name = "panda"  # panda_finger_joint2 mimics panda_finger_joint1 (multiplier 1)
    free, followed = our_chain(name), our_chain(name, mimic=True)
    assert "panda_finger_joint2" in free.get_joint_parameter_names()
    assert followed.get_joint_parameter_names() == [n for n in free.get_joint_parameter_names()
                                                    if n != "panda_finger_joint2"]
    th = torch.as_tensor(np.random.default_rng(4).uniform(0, 0.04, (5, followed.n_joints)))
    names = free.get_joint_parameter_names()
    th_free = torch.zeros(5, free.n_joints, dtype=torch.float64)
    for k, n in enumerate(followed.get_joint_parameter_names()):
        th_free[:, names.index(n)] = th[:, k]
    th_free[:, names.index("panda_finger_joint2")] = th[:, names.index("panda_finger_joint1")]
    a, b = followed.forward_kinematics(th), free.forward_kinematics(th_free)
    assert all(err(a[f].get_matrix(), b[f].get_matrix()) < 1e-15 for f in a)
    ref = numpy_model(name, mimic=True).forward_kinematics(th.numpy())
    assert err(a["panda_rightfinger"].get_matrix(), ref[:, numpy_model(name).frame_index("panda_rightfinger")]) < 1e-12
    # A serial chain to the follower's link has no leader to drive it.
    with pytest.raises(URDFError, match="mimic"):
        fpk.SerialChain(followed, "panda_rightfinger")
    assert fpk.SerialChain(free, "panda_rightfinger").n_joints == 8


# --------------------------------------------------------------------------
# Transform3d, bad input
# --------------------------------------------------------------------------


def test_transform3d():
    rng = np.random.default_rng(5)
    quat_xyzw = rng.normal(size=(3, 4))
    quat_xyzw /= np.linalg.norm(quat_xyzw, axis=1, keepdims=True)
    pos = rng.normal(size=(3, 3))
    wxyz = quat_xyzw[:, [3, 0, 1, 2]]
    t = fpk.Transform3d(rot=wxyz, pos=pos, dtype=torch.float64)
    M = np.stack([np.block([[quat_matrix(q), p[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])
                  for q, p in zip(quat_xyzw, pos)])
    assert err(t.get_matrix(), M) < 1e-15 and len(t) == 3
    assert err(t.inverse().get_matrix(), np.linalg.inv(M)) < 1e-14
    assert err(t.compose(t.inverse()).get_matrix(), np.broadcast_to(np.eye(4), (3, 4, 4))) < 1e-14
    points = rng.normal(size=(5, 3))
    assert err(t.transform_points(torch.as_tensor(points)),
               np.einsum("nij,pj->npi", M[:, :3, :3], points) + M[:, None, :3, 3]) < 1e-14
    R = rodrigues([1, 2, 3], 0.7)
    single = fpk.Transform3d(rot=R, dtype=torch.float64)
    assert err(single.transform_points(torch.as_tensor(points)), points @ R.T) < 1e-15
    assert torch.equal(t[1].get_matrix(), t.get_matrix()[1:2])  # indexing keeps the batch axis
    assert err(t[1].get_matrix(), M[1:2]) < 1e-15  # and the indexed pose is the independent one
    assert t.to(dtype=torch.float32).get_matrix().dtype == torch.float32
    with pytest.raises(InvalidInputError, match="matrix"):
        fpk.Transform3d(matrix=torch.zeros(3, 3))


def test_bad_input_raises_our_errors():
    chain = our_chain("ur5")
    n = chain.n_joints
    names = chain.get_joint_parameter_names()
    with pytest.raises(InvalidInputError, match="th: expected shape"):
        chain.forward_kinematics(torch.zeros(2, n + 1))
    with pytest.raises(InvalidInputError, match="th: expected shape"):
        chain.forward_kinematics(torch.zeros(2, 3, n))
    with pytest.raises(InvalidInputError, match="non-finite"):
        chain.forward_kinematics([math.nan] + [0.0] * (n - 1))
    with pytest.raises(JointNotFoundError, match="shoulder_pan_jiont"):
        chain.forward_kinematics({**{k: 0.0 for k in names}, "shoulder_pan_jiont": 0.0})
    with pytest.raises(InvalidInputError, match="no value for 1 joints: elbow_joint"):
        chain.forward_kinematics({k: 0.0 for k in names if k != "elbow_joint"})
    with pytest.raises(FrameNotFoundError, match="tool9"):
        chain.get_frame_indices("tool9")
    with pytest.raises(FrameNotFoundError):
        chain.forward_kinematics(torch.zeros(n), frame_indices=[999])
    data = urdf_bytes("ur5")
    with pytest.raises(FrameNotFoundError, match="tool9"):
        fpk.build_serial_chain_from_urdf(data, "tool9")
    with pytest.raises(FrameNotFoundError, match="bse_link"):
        fpk.build_serial_chain_from_urdf(data, "tool0", "bse_link")
    with pytest.raises(InvalidInputError, match="not below"):
        fpk.build_serial_chain_from_urdf(data, "base_link", "tool0")
    with pytest.raises(InvalidInputError, match="URDF text"):
        fpk.build_chain_from_urdf(str(robots.urdf_path("ur5")))
    with pytest.raises(InvalidInputError, match="URDF text"):
        fpk.build_chain_from_urdf(42)
    serial = fpk.build_serial_chain_from_urdf(data, "tool0")
    with pytest.raises(InvalidInputError, match="locations"):
        serial.jacobian(torch.zeros(n), locations=[0.0, 1.0])
    with pytest.raises(InvalidInputError, match="locations"):
        serial.jacobian(torch.zeros(n), locations=[0.0, math.inf, 1.0])
    # Both are ValueError / KeyError, as pytorch-kinematics' callers expect.
    assert issubclass(InvalidInputError, ValueError) and issubclass(FrameNotFoundError, KeyError)


def test_missing_axis_is_urdf_x_not_pytorch_kinematics_z():
    text = ('<robot name="t"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
            '</joint></robot>')
    ours = fpk.build_chain_from_urdf(text).to(dtype=torch.float64)
    R = ours.forward_kinematics([0.5])["b"].get_matrix()[0, :3, :3]
    assert err(R, rodrigues([1, 0, 0], 0.5)) < 1e-15
    with quiet_pk():
        theirs = pkk.build_chain_from_urdf(text).to(dtype=torch.float64)
    assert err(theirs.forward_kinematics([0.5])["b"].get_matrix()[0, :3, :3], rodrigues([0, 0, 1], 0.5)) < 1e-6
