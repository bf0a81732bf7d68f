"""The cross-validation harness: finite-screw against Pinocchio, MuJoCo, Drake,
pytorch-kinematics, and any library behind the public adapter protocol.

>>> import finite_screw.validation as validation
>>> validation.assert_agrees("panda")          # raises AssertionError on disagreement
>>> result = validation.run_validation("panda,tiago", configs=64,
...                                    peers=("pinocchio", "mujoco", "drake", "my_fk:MyFK"))
>>> validation.write_report(result, "results")  # agreement.{md,csv,json,png}

Modules:

- ``adapters``: the protocol (``adapters.base``), the registry of names / entry
  points / ``module:Class``, and one module per system; every call into a peer
  library (Pinocchio, MuJoCo, Drake, pytorch-kinematics) is there: the
  benchmarks' native loops, second order, MJCF/SDF loading, corpus poses;
- ``sampling`` (seeded configurations with their regime), ``compare``
  (metrics, tolerance classes, outlier votes, fault checks), ``harness`` (the
  run and its quantity table), ``sweep`` (serial, worker processes, Dask),
  ``report`` (agreement.{md,csv,json,png}), ``pytest_plugin`` (a fixture for
  users' URDFs);
- sweeps beside ``make validate``'s main run: ``corpus`` (the MJCF/URDF/SDF
  files of pip packages against MuJoCo, Pinocchio and Drake; its files in
  ``corpus_files``, its report in ``corpus_report``), ``second_order``
  (J-dot, accelerations, Hessians against Pinocchio, MuJoCo, Drake),
  ``core_residuals`` (the group laws over random screws, against
  ``references``), ``float32_error`` (the torch backend's float32 error);
- the ``finite-screw bench`` suites: ``bench`` (core), ``bench_peers``
  (peers), ``bench_second_order`` (second-order), ``bench_ik`` (ik);
- ``summarize`` (results/README.md) and ``plots`` (the figures), ``_io``
  (atomic writes).

The peers are imported only when used: ``pip install 'finite-screw[validation]'``.
"""

from .harness import Result, assert_agrees, resolve_robots, run_validation


def write_report(result, out_dir):
    """``validation.report.write_report`` (imported late: it needs matplotlib)."""
    from .report import write_report as _write

    return _write(result, out_dir)


__all__ = ["Result", "assert_agrees", "resolve_robots", "run_validation", "write_report"]
