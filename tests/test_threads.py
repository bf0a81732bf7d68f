"""The compiled evaluator called from several threads at once.

Its batch kernels release the GIL, so threads really run them side by side
(the one-configuration kernels keep it: too short for releasing it to pay);
nothing they write is shared (each call allocates its scratch, the packed
model arrays are never written). Threads here call FK and Jacobians on one
robot (whose plan caches they fill concurrently, from a fresh robot) and on
different robots, at every path (one configuration, small batches one
configuration at a time, lane blocks, frame subsets, ``out=``), and every result
must equal the numpy reference computed beforehand, to the 1e-13 of
tests/test_kernels.py.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from finite_screw import Robot, robots
from finite_screw.settings import numba_available

from robot_utils import read_tree, sample_q

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed ('finite-screw[fast]')")

TOL = 1e-13
THREADS = 6
ROUNDS = 25
REFERENCES = ("world", "local", "local_world_aligned")


def _load(name: str) -> tuple[Robot, object]:
    path = robots.test_urdf_path(name) if name in robots.test_urdf_names() else robots.urdf_path(name)
    text = path.read_text()
    return Robot.from_urdf(text), read_tree(text)


def _work(robot: Robot, tree, seed: int) -> list:
    """Calls of every path, each with its numpy reference: ``[(call, expected)]``."""
    rng = np.random.default_rng(seed)
    Q = sample_q(robot, 150, rng, "uniform", tree)
    frames = robot.frame_names
    some = [frames[-1], frames[len(frames) // 2]]
    F = len(frames)
    calls = []
    for B in (None, 1, 5, 40, 150):  # None: one configuration (nq,)
        q = Q[0] if B is None else Q[:B]
        calls.append((lambda q=q: robot.forward_kinematics(q, backend="numba"),
                      robot.forward_kinematics(q, backend="numpy")))
        calls.append((lambda q=q: robot.forward_kinematics(q, frames=some, backend="numba"),
                      robot.forward_kinematics(q, frames=some, backend="numpy")))
        for reference in REFERENCES:
            calls.append((lambda q=q, r=reference: robot.jacobian(q, frames[-1], r, backend="numba"),
                          robot.jacobian(q, frames[-1], reference, backend="numpy")))
        calls.append((lambda q=q: _joined(robot.jacobian_and_pose(q, some[1], "local", backend="numba")),
                      _joined(robot.jacobian_and_pose(q, some[1], "local", backend="numpy"))))
    q = Q[:70]
    calls.append((lambda q=q: robot.forward_kinematics(q, backend="numba", out=np.empty((70, F, 4, 4))),
                  robot.forward_kinematics(q, backend="numpy")))
    return calls


def _joined(J_and_T) -> np.ndarray:
    """``jacobian_and_pose``'s two results as one array (the hammer compares one)."""
    return np.concatenate([J_and_T[0].ravel(), J_and_T[1].ravel()])


def _hammer(jobs: list) -> list:
    """Run every job list in its own thread, all released at once, ``ROUNDS``
    times each in a shuffled order; returns the largest error per thread."""
    barrier = threading.Barrier(len(jobs))

    def worker(k):
        calls = jobs[k]
        order = np.random.default_rng(k).permutation(len(calls) * ROUNDS) % len(calls)
        barrier.wait()
        worst = 0.0
        for i in order:
            call, expected = calls[i]
            got = call()
            assert got.shape == expected.shape
            worst = max(worst, float(np.abs(got - expected).max(initial=0.0)))
        return worst

    with ThreadPoolExecutor(len(jobs)) as pool:
        return list(pool.map(worker, range(len(jobs))))


def test_threads_on_one_robot_agree_with_numpy():
    robot, tree = _load("panda")
    jobs = [_work(robot, tree, seed) for seed in range(THREADS)]  # numpy references first
    errors = _hammer(jobs)  # the numba evaluator is bound, and its plans built, under contention
    assert max(errors) <= TOL, errors


def test_threads_on_different_robots_agree_with_numpy():
    loaded = [_load(name) for name in ("panda", "pr2", "tree_all_types")]
    jobs = [_work(*loaded[k % len(loaded)], seed=k) for k in range(THREADS)]
    errors = _hammer(jobs)
    assert max(errors) <= TOL, errors


def test_calls_leave_the_packed_model_untouched():
    """Nothing a call writes is shared: the arrays the kernels read are the
    same bytes after calls of every path."""
    robot, tree = _load("tree_all_types")
    ev = robot.evaluator("numba")
    calls = _work(robot, tree, seed=3)
    for call, _ in calls:  # builds every plan
        call()
    packed = [ev._all, *[hit[0] for hit in ev._frame_plans.values()], *[hit[0] for hit in ev._jacobian_plans.values()]]
    assert len(packed) == 1 + 1 + len(REFERENCES) + 1  # all frames, a subset, a Jacobian's, jacobian_and_pose's
    before = [m.copy() for m in packed]
    for call, expected in calls:
        assert np.abs(call() - expected).max(initial=0.0) <= TOL
    for m, m0 in zip(packed, before):
        assert np.array_equal(m, m0)
