"""The cross-validation harness: finite-screw against Pinocchio and pytorch-kinematics.

>>> import finite_screw.validation as validation
>>> validation.assert_agrees("panda")          # raises AssertionError on disagreement
>>> result = validation.run_validation("panda,tiago", configs=64)
>>> validation.write_report(result, "results")  # agreement.{md,csv,json,png}

Modules: ``adapters`` (one per system, same interface), ``sampling``
(seeded configurations with their regime), ``compare`` (metrics,
tolerances, outlier attribution), ``harness`` (the run), ``report``
(the files). The peers are imported only when used:
``pip install 'finite-screw[validation]'``.
"""

from .harness import Result, assert_agrees, resolve_robots, run_validation


def write_report(result, out_dir):
    """``validation.report.write_report`` (imported late: it needs matplotlib)."""
    from .report import write_report as _write

    return _write(result, out_dir)


__all__ = ["Result", "assert_agrees", "resolve_robots", "run_validation", "write_report"]
