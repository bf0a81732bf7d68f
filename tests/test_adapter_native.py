"""The adapters' calls beyond the protocol: the libraries' own loops (the
benchmarks time them), and the corpus sweep's split into files / sweep / report.

Each native loop is checked by what it leaves in its library's state after the
last configuration: the pose it computed, against finite-screw's numpy FK of
the same configuration (an independent system), to 1e-10.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw import registry
from finite_screw.validation.sampling import sample

TOL = 1e-10


def _case(name="panda", n=5, floating_base=False):
    path = registry.urdf_path(name)
    robot = Robot.from_urdf(str(path), mimic=False, floating_base=floating_base)
    Q = sample(list(robot.joint_types), robot.lower, robot.upper, n, 3).Q
    return path, robot, Q


def _ours(robot, q, frame):
    return robot.forward_kinematics(q, [frame], backend="numpy")[0]


@pytest.mark.parametrize("name,floating", [("panda", False), ("talos_reduced", True)])
def test_pinocchio_loops_leave_the_last_pose(name, floating):
    pytest.importorskip("pinocchio")
    from finite_screw.validation.adapters import PinocchioAdapter

    path, robot, Q = _case(name, floating_base=floating)
    ee = robot.frame_names[-1]
    ad = PinocchioAdapter(path, mimic=False, joint_names=list(robot.joint_names), floating_base=floating)
    P = ad.native_configurations(Q)
    assert all(p.flags.c_contiguous and p.shape == (ad.model.nq,) for p in P)
    for loop in (ad.fk_loop(P), ad.fk_loop(P, read_pose_of=ee)):
        loop()
        assert np.abs(ad.data.oMf[ad.frame_id(ee)].homogeneous - _ours(robot, Q[-1], ee)).max() <= TOL
    ad.jacobian_loop(P, ee)()  # computeFrameJacobian places the frame too
    assert np.abs(ad.data.oMf[ad.frame_id(ee)].homogeneous - _ours(robot, Q[-1], ee)).max() <= TOL
    loops = ad.native_loops(robot.frame_names, ee)
    assert sorted(q for _, q in loops) == ["fk", "jacobian"]
    for prepare, loop in loops.values():
        loop(prepare(Q))
    with pytest.raises(KeyError, match="no_such_frame"):
        ad.fk_loop(P, read_pose_of="no_such_frame")


def test_mujoco_loops_leave_the_last_pose():
    pytest.importorskip("mujoco")
    from finite_screw.validation.adapters import MujocoAdapter

    path, robot, Q = _case()
    ee = registry.end_effector("panda")
    ad = MujocoAdapter(path, mimic=False, joint_names=list(robot.joint_names))
    loops = ad.native_loops(robot.frame_names, ee)
    b = ad.body_id(ee)
    for (label, quantity), (prepare, loop) in loops.items():
        loop(prepare(Q))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = ad.data.xmat[b].reshape(3, 3), ad.data.xpos[b]
        assert np.abs(T - _ours(robot, Q[-1], ee)).max() <= TOL, label
    with pytest.raises(KeyError, match="no_such_body"):
        ad.body_id("no_such_body")


def test_drake_loops_leave_the_last_pose():
    pytest.importorskip("pydrake")
    from finite_screw.validation.adapters import DrakeAdapter

    path, robot, Q = _case()
    ee = registry.end_effector("panda")
    ad = DrakeAdapter(path, mimic=False, joint_names=list(robot.joint_names))
    for (label, quantity), (prepare, loop) in ad.native_loops(robot.frame_names, ee).items():
        loop(prepare(Q))
        T = ad.plant.EvalBodyPoseInWorld(ad.context, ad.bodies[ee]).GetAsMatrix4()
        assert np.abs(T - _ours(robot, Q[-1], ee)).max() <= TOL, label


def test_a_third_party_adapter_has_no_native_loop():
    from finite_screw.validation.adapters import Adapter

    assert Adapter().native_loops(["a"], "a") == {}


def test_pytorch_kinematics_serial_chain_is_the_frames_jacobian():
    """The torch benchmark's SerialChain: its Jacobian against finite-screw's."""
    pytest.importorskip("pytorch_kinematics")
    import torch

    from finite_screw.validation.adapters import PytorchKinematicsAdapter

    path, robot, Q = _case()
    ee = registry.end_effector("panda")
    ad = PytorchKinematicsAdapter(path, mimic=False, joint_names=list(robot.joint_names))
    serial = ad.serial_chain(ee)
    column = {n: i for i, n in enumerate(robot.joint_names)}
    cols = [column[n] for n in serial.get_joint_parameter_names()]
    with torch.no_grad():
        J = serial.jacobian(torch.as_tensor(Q[:, cols], dtype=torch.float64)).numpy()
    ours = robot.jacobian(Q, ee, "local_world_aligned", backend="numpy")[:, :, cols]
    assert np.abs(J - ours).max() <= 1e-5  # its parser rounds the file to float32 (tolerance class)


# ---------------------------------------------------------------------- the corpus sweep, split


def test_corpus_modules_split_by_concern():
    from finite_screw.validation import corpus, corpus_files, corpus_report

    assert corpus.sdf_files is corpus_files.sdf_files and callable(corpus.sdf_rows)
    assert corpus.POSE_TOL == corpus_report.POSE_TOL == 1e-10 and corpus.JAC_TOL == 1e-9
    for name in ("MujocoModel", "drake_link_poses", "pinocchio_mjcf", "pytorch_kinematics_mjcf"):
        assert getattr(corpus, name).__module__.startswith("finite_screw.validation.adapters."), name


def test_corpus_command_line_still_runs():
    out = subprocess.run([sys.executable, "-m", "finite_screw.validation.corpus", "--help"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "--configs" in out.stdout


def test_model_features_follow_includes(tmp_path):
    """The features come from the file and the files it includes (written here)."""
    from finite_screw.validation.corpus_files import model_features, root_tag

    (tmp_path / "part.xml").write_text('<mujoco><worldbody><frame><body name="b"><joint type="ball"/>'
                                       "</body></frame></worldbody></mujoco>")
    top = tmp_path / "top.xml"
    top.write_text('<mujoco><compiler eulerseq="XYZ"/><include file="part.xml"/></mujoco>')
    assert root_tag(top) == "mujoco"
    assert model_features(top, None) == ["include", "frame", "ball joint", "uppercase (extrinsic) eulerseq"]
    (tmp_path / "bad.xml").write_text("<mujoco")
    assert root_tag(tmp_path / "bad.xml") is None


def test_core_benchmark_robots():
    """The core suite times an arm, a floating-base humanoid and a branched hand."""
    from finite_screw.validation import bench

    kinds = {registry.info(n).kind for n in bench.DEFAULT_ROBOTS}
    assert "panda" in bench.DEFAULT_ROBOTS and {"humanoid", "hand"} <= kinds
    assert [bench.floating_base_of(n) for n in bench.DEFAULT_ROBOTS] == [registry.info(n).kind == "humanoid"
                                                                  for n in bench.DEFAULT_ROBOTS]
    hand = Robot.from_urdf(str(registry.urdf_path("allegro_right")), mimic=False)
    parents = [j.parent for j in hand.joints]
    assert max(parents.count(p) for p in set(parents)) >= 4  # branched: four fingers on one palm


def test_pinocchio_kind_names_the_joint_it_cannot_map():
    from finite_screw.validation.adapters.pinocchio_peer import pinocchio_kind

    class Composite:  # what Pinocchio's JointModelComposite answers
        def shortname(self):
            return "JointModelComposite"

    with pytest.raises(ValueError, match="'hip'.*JointModelComposite"):
        pinocchio_kind(Composite(), "hip")
