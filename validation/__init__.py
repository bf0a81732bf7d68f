"""The cross-validation harness: finite-screw against Pinocchio, MuJoCo, Drake,
pytorch-kinematics, and any library behind the public adapter protocol.

>>> import finite_screw.validation as validation
>>> validation.assert_agrees("panda")          # raises AssertionError on disagreement
>>> result = validation.run_validation("panda,tiago", configs=64,
...                                    peers=("pinocchio", "mujoco", "drake", "my_fk:MyFK"))
>>> validation.write_report(result, "results")  # agreement.{md,csv,json,png}

Modules: ``adapters`` (the protocol in ``adapters.base``, one module per
system, the registry of names / entry points / ``module:Class``),
``sampling`` (seeded configurations with their regime), ``compare`` (metrics,
tolerance classes, outlier votes, fault checks), ``harness`` (the run and its
quantity table), ``sweep`` (serial, worker processes, Dask), ``report`` (the
files), ``bench_peers`` (the "peers" bench suite). The peers are imported only
when used: ``pip install 'finite-screw[validation]'``.
"""

from .harness import Result, assert_agrees, resolve_robots, run_validation


def write_report(result, out_dir):
    """``validation.report.write_report`` (imported late: it needs matplotlib)."""
    from .report import write_report as _write

    return _write(result, out_dir)


__all__ = ["Result", "assert_agrees", "resolve_robots", "run_validation", "write_report"]
