"""Drake's view of our mechanisms (THEORY.md: Drake's MuJoCo parser turns each connect into a
ball constraint, and a loop is solved through InverseKinematics with
AddMultibodyPlantConstraints): at configurations we assembled, every constraint that
AddMultibodyPlantConstraints adds holds to 1e-9."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from finite_screw import Robot
from finite_screw.closures import assemble, integrate
from finite_screw.io.equality import read_mjcf_actuated, read_mjcf_closures

MECH = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"

SKIPS = {
    # Drake 1.51: "The tag 'weld' found as a child of 'equality' is currently unsupported and will be ignored."
    "bennett": "Drake 1.51's MuJoCo parser ignores <weld> equalities",
    # Drake 1.51 composes a body's two hinges (u_ix then u_iy) differently from MuJoCo: with
    # u1x=0.3, u1y=0.2 body cyl1's rotation differs from MuJoCo's by 0.13 (each hinge alone
    # agrees to 2e-16; ours agrees with MuJoCo, tests/test_closures.py).
    "stewart": "Drake 1.51's MuJoCo parser composes several joints in one body unlike MuJoCo",
}


@pytest.mark.parametrize("name", ["fourbar", "bennett", "delta", "delta_tree", "prs3", "stewart"])
def test_drake_plant_constraints_hold_at_our_assembled_q(name):
    if name in SKIPS:
        pytest.skip(SKIPS[name])
    pytest.importorskip("pydrake", reason="Drake is a peer extra")
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RollPitchYaw, RotationMatrix
    from pydrake.multibody.inverse_kinematics import AddMultibodyPlantConstraints, InverseKinematics
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    path = MECH / f"{name}.xml"
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    ik = InverseKinematics(plant)
    bindings = AddMultibodyPlantConstraints(plant, ik.q(), ik.get_mutable_prog(), ik.context())
    n_ball = sum(type(b.evaluator()).__name__ == "PositionConstraint" for b in bindings)

    robot = Robot.from_file(path)
    closures = read_mjcf_closures(path, robot)
    assert n_ball == sum(c.kind == "point" for c in closures)
    hold = read_mjcf_actuated(path, robot)
    rng = np.random.default_rng(0)
    Q = assemble(robot, closures, integrate(robot, robot.neutral, 0.03 * rng.normal(size=(4, robot.nv))), hold=hold)
    assert Q.converged.all()
    for q in Q.q:
        qd = np.zeros(plant.num_positions())
        for j in robot.joints:
            dj = plant.GetJointByName(j.name)
            x = q[j.q_slice]
            if j.type == "floating":  # Drake: [qw qx qy qz x y z]
                xd = [x[6], x[3], x[4], x[5], x[0], x[1], x[2]]
            elif j.type == "ball":  # Drake's MuJoCo parser makes a ball a BallRpyJoint
                xd = RollPitchYaw(RotationMatrix(Quaternion(w=x[3], x=x[0], y=x[1], z=x[2]))).vector()
            else:
                xd = x
            qd[dj.position_start():dj.position_start() + dj.num_positions()] = xd
        for b in bindings:
            value = ik.prog().EvalBinding(b, qd)
            ev = b.evaluator()
            violation = np.maximum(ev.lower_bound() - value, 0) + np.maximum(value - ev.upper_bound(), 0)
            assert np.abs(violation).max() <= 1e-9, type(ev).__name__
