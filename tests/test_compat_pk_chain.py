"""The drop-in's Chain/SerialChain API beyond FK and Jacobians (joints, limits,
the Frame tree, print_tree, find_*, the tensor kernels), each against
pytorch-kinematics itself on the same URDF, and the float64 limits of a
float32 chain against the file's text."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pkk = pytest.importorskip("pytorch_kinematics")

import finite_screw.compat.pytorch_kinematics as fpk  # noqa: E402
from finite_screw import robots  # noqa: E402
from finite_screw.errors import FrameNotFoundError, InvalidInputError  # noqa: E402

from test_compat_pytorch_kinematics import quiet_pk, urdf_bytes  # noqa: E402

ROBOTS = ("panda", "ur5", "kinova", "tiago")


def chains(name, dtype=torch.float64):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = fpk.build_chain_from_urdf(urdf_bytes(name)).to(dtype=dtype)
    with quiet_pk():
        theirs = pkk.build_chain_from_urdf(urdf_bytes(name)).to(dtype=dtype)
    return ours, theirs


def continuous_joints(name) -> set:
    return {m for m in re.findall(rb'<joint[^>]*name="([^"]+)"[^>]*type="continuous"', urdf_bytes(name))} | \
        {m for m in re.findall(rb'<joint[^>]*type="continuous"[^>]*name="([^"]+)"', urdf_bytes(name))}


@pytest.mark.parametrize("name", ROBOTS)
def test_joints_and_limits_match_pytorch_kinematics(name):
    ours, theirs = chains(name)
    continuous = {n.decode() for n in continuous_joints(name)}
    jo, jt = ours.get_joints(), theirs.get_joints()
    assert [j.name for j in jo] == [j.name for j in jt]
    for a, b in zip(jo, jt):
        assert a.joint_type == b.joint_type, a.name
        assert torch.allclose(a.axis, b.axis, atol=1e-7), a.name
        assert a.velocity_limits == b.velocity_limits, a.name
        assert a.effort_limits == b.effort_limits, a.name
        if a.name in continuous:  # a documented difference: continuous joints are unbounded
            assert a.limits is None
        else:
            assert a.limits == b.limits, a.name  # the same float64 parse of the same text
        assert torch.allclose(a.offset.get_matrix(), b.offset.get_matrix(), atol=1e-6), a.name
    lo, hi = ours.get_joint_limits()
    lo_t, hi_t = theirs.get_joint_limits()
    for k, j in enumerate(jo):
        if j.name in continuous:
            assert (lo[k], hi[k]) == (-math.inf, math.inf)
        else:
            assert (lo[k], hi[k]) == (lo_t[k], hi_t[k])
    assert ours.get_joint_velocity_limits() == theirs.get_joint_velocity_limits()
    assert ours.get_joint_effort_limits() == theirs.get_joint_effort_limits()
    th = torch.as_tensor(np.random.default_rng(0).uniform(-4, 4, (5, ours.n_joints)))
    assert torch.equal(ours.clamp(th), torch.clamp(th, torch.tensor(lo, dtype=torch.float64),
                                                   torch.tensor(hi, dtype=torch.float64)))


@pytest.mark.parametrize("name", ROBOTS)
def test_tree_names_and_print_tree_match_pytorch_kinematics(name):
    ours, theirs = chains(name)
    assert ours.print_tree(do_print=False) == theirs.print_tree(do_print=False)
    assert str(ours) == str(theirs)
    assert "└── " in str(ours)
    assert ours.get_link_names() == theirs.get_link_names()
    assert ours.get_joint_parent_frame_names() == theirs.get_joint_parent_frame_names()
    assert ours.get_joint_parent_frame_names(False) == theirs.get_joint_parent_frame_names(False)
    ours_jc = [(j.name, [link.name for link in links]) for j, links in ours.get_joints_and_child_links()]
    theirs_jc = [(j.name, [link.name for link in links]) for j, links in theirs.get_joints_and_child_links()]
    assert ours_jc == theirs_jc
    for frame in theirs.get_frame_names(exclude_fixed=False):
        f = ours.find_frame(frame)
        assert f.name == frame and [c.name for c in f.children] == [c.name for c in theirs.find_frame(frame).children]
        assert ours.find_link(frame).name == frame
    for j in theirs.get_joints():
        assert ours.find_joint(j.name).name == j.name
    assert ours.find_frame("no_such_frame") is None and ours.find_joint("no_such_joint") is None
    assert ours.find_link("no_such_link") is None
    assert ours.frame_to_idx == theirs.frame_to_idx and ours.idx_to_frame == theirs.idx_to_frame


@pytest.mark.parametrize("name", ("panda", "ur5"))
def test_tensor_kernels_match_pytorch_kinematics(name):
    ours, theirs = chains(name)
    th = torch.as_tensor(np.random.default_rng(1).uniform(-2, 2, (6, ours.n_joints)))
    T_ours, T_theirs = ours.forward_kinematics_tensor(th), theirs.forward_kinematics_tensor(th)
    assert T_ours.shape == T_theirs.shape == (len(theirs.idx_to_frame), 6, 4, 4)
    assert float((T_ours - T_theirs).abs().max()) < 1e-6
    ee = robots.end_effector(name)
    with quiet_pk():
        s_theirs = pkk.build_serial_chain_from_urdf(urdf_bytes(name), ee).to(dtype=torch.float64)
    s_ours = fpk.SerialChain(ours, ee)
    th = th[:, : s_ours.n_joints]
    J, T = s_ours.jacobian_tensor(th, ret_eef_pose=True)
    J_t, T_t = s_theirs.jacobian_tensor(th, ret_eef_pose=True)
    assert float((J - J_t).abs().max()) < 1e-6 and float((T - T_t).abs().max()) < 1e-6
    assert torch.equal(s_ours.jacobian_tensor(th), s_ours.jacobian(th))


def test_float32_chain_keeps_float64_limits():
    """z1's elbow upper limit is 2.9670597283903604 in the file; a float32 chain
    must not round it (float32: 2.96705961227417)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = fpk.build_chain_from_urdf(urdf_bytes("z1"))
    assert chain.dtype == torch.float32 and chain.low.dtype == torch.float32
    text = urdf_bytes("z1").decode()
    lo, hi = chain.get_joint_limits()
    assert 2.9670597283903604 in hi
    for j, l, h in zip(chain.get_joints(), lo, hi):
        m = re.search(r'<joint name="%s".*?<limit[^>]*lower="([^"]+)"[^>]*upper="([^"]+)"' % re.escape(j.name),
                      text, re.S)
        assert (l, h) == (float(m.group(1)), float(m.group(2))), j.name
        assert j.limits == (l, h)
    assert chain.to(dtype=torch.float64).get_joint_limits() == (lo, hi)


def test_exclude_fixed_false_lists_fixed_joints():
    """A documented difference: pytorch-kinematics ignores exclude_fixed below the root."""
    ours, theirs = chains("panda")
    names = ours.get_joint_parameter_names(exclude_fixed=False)
    assert "panda_joint8" in names and "panda_hand_joint" in names  # fixed joints of panda
    assert [n for n in names if n in set(ours.get_joint_parameter_names())] == ours.get_joint_parameter_names()
    assert theirs.get_joint_parameter_names(exclude_fixed=False) == theirs.get_joint_parameter_names()


def test_defaults_and_bad_names():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = fpk.build_chain_from_urdf(urdf_bytes("ur5"))
    assert chain.dtype == torch.float32 and chain.device == torch.device("cpu")
    assert chain.forward_kinematics(torch.zeros(chain.n_joints))["tool0"].get_matrix().dtype == torch.float32
    with pytest.raises(FrameNotFoundError, match="tool9"):
        fpk.SerialChain(chain, "tool9")
    with pytest.raises(InvalidInputError, match="chain"):
        fpk.SerialChain("ur5", "tool0")


def test_second_derivatives_on_the_default_path():
    """The package docstring's gradient promise: a Hessian of an FK output on the
    default (CPU fast) path equals central differences of its gradient."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        serial = fpk.build_serial_chain_from_urdf(urdf_bytes("ur5"), "tool0").to(dtype=torch.float64)
    th = torch.as_tensor(np.random.default_rng(3).uniform(-2, 2, (1, 6)))

    def f(t):
        T = serial.forward_kinematics(t).get_matrix()[0]
        return T[:3, 3].sum() + T[0, 1]

    H = torch.autograd.functional.hessian(f, th).reshape(6, 6)

    def grad(t):
        t = t.clone().requires_grad_()
        return torch.autograd.grad(f(t), t)[0][0]

    e, eye = 1e-5, torch.eye(6, dtype=torch.float64)
    fd = torch.stack([(grad(th + e * eye[k]) - grad(th - e * eye[k])) / (2 * e) for k in range(6)])
    assert float((H - fd).abs().max()) < 1e-8


def test_top_level_names_cover_pytorch_kinematics():
    """Every public function and class of pytorch-kinematics' top level, except
    the listed uncovered ones (file-parser and geometry classes, perturbations)."""
    import types

    uncovered = {"Box", "Cylinder", "Mesh", "Sphere", "URDF", "SDF", "MjModelBodyViews", "body_to_geoms",
                 "sample_perturbations", "lru_cache", "Callable", "Dict", "Optional", "Sequence", "Union"}
    theirs = {k for k in dir(pkk) if not k.startswith("_") and not isinstance(getattr(pkk, k), types.ModuleType)}
    assert theirs - uncovered <= set(dir(fpk)), sorted(theirs - uncovered - set(dir(fpk)))
    for module in ("chain", "frame", "ik", "transforms", "rotation_conversions", "so3", "transform3d", "urdf",
                   "mjcf", "sdf"):
        assert isinstance(getattr(fpk, module), types.ModuleType), module
    th = {"a": torch.zeros(3), "b": torch.zeros(3)}
    for fn in ("get_n_joints", "get_batch_size"):
        assert getattr(fpk, fn)(th) == getattr(pkk, fn)(th) and getattr(fpk, fn)([0.0, 1.0]) == getattr(pkk, fn)([0.0, 1.0])
    assert fpk.get_dict_elem_shape(th) == tuple(pkk.get_dict_elem_shape(th))
    a, n = fpk.ensure_2d_tensor([0.0, 1.0], torch.float64, "cpu")
    b, m = pkk.ensure_2d_tensor([0.0, 1.0], torch.float64, "cpu")
    assert torch.equal(a, b) and n == m
    assert fpk.JOINT_TYPE_MAP == pkk.urdf.JOINT_TYPE_MAP
