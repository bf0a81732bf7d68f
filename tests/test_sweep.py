"""Sweeps that scale: --jobs N and a Dask cluster give exactly the serial records.

The reference is the serial, in-process run (jobs=0). A crash of a worker
process (a planted SIGSEGV, like MuJoCo's on nv = 0) must become a recorded
failure of that robot only.
"""

from __future__ import annotations

import pytest

from finite_screw import robots
from finite_screw.validation import harness, sweep

PLANAR_2R = str(robots.test_urdf_path("planar_2r"))
TREE = str(robots.test_urdf_path("tree_all_types"))
ROBOTS = [PLANAR_2R, TREE, "ur5"]
PEERS = ("pinocchio", "mujoco")


def _same(a, b):
    assert a.records == b.records  # same records, same numbers, same order
    assert a.load_failures == b.load_failures
    assert a.skipped == b.skipped
    assert a.notes == b.notes


@pytest.fixture(scope="module")
def serial():
    result = harness.run_validation(ROBOTS, configs=6, peers=PEERS, jobs=0)
    assert {r.robot for r in result.records} == {"planar_2r", "tree_all_types", "ur5"}
    return result


def test_two_worker_processes_reproduce_the_serial_run(serial):
    _same(harness.run_validation(ROBOTS, configs=6, peers=PEERS, jobs=2), serial)


def test_a_local_dask_cluster_reproduces_the_serial_run(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        result = harness.run_validation(ROBOTS, configs=6, peers=PEERS,
                                        scheduler=cluster.scheduler_address)
    _same(result, serial)
    assert result.environment["execution"].startswith("dask")


def test_a_crashing_peer_is_a_recorded_failure_and_the_sweep_goes_on():
    result = harness.run_validation([PLANAR_2R, TREE], configs=4, jobs=1,
                                    peers=("pinocchio", "third_party_adapters:Segfaults"))
    (crash,) = [f for f in result.load_failures if f.stage == "crash"]
    assert crash.robot == "planar_2r" and "SIGSEGV" in crash.error
    assert {r.robot for r in result.records} == {"tree_all_types"}  # the next robot ran
    assert not result.ok


def test_a_hung_peer_is_killed_after_the_robot_timeout():
    result = harness.run_validation([PLANAR_2R, TREE], configs=4, jobs=1, robot_timeout=5,
                                    peers=("pinocchio", "third_party_adapters:Hangs"))
    (crash,) = [f for f in result.load_failures if f.stage == "crash"]
    assert crash.robot == "planar_2r" and "robot-timeout" in crash.error
    assert {r.robot for r in result.records} == {"tree_all_types"}


def _square(x):
    return x * x


def test_run_tasks_keeps_task_order_and_rejects_negative_jobs():
    assert sweep.run_tasks(range(7), _square, None, jobs=3) == [x * x for x in range(7)]
    with pytest.raises(ValueError, match="jobs"):
        sweep.run_tasks([1], _square, None, jobs=-1)
