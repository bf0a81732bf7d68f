"""``finite_screw.validation.assert_agrees``: the one-line conformance check.

>>> from finite_screw.validation import assert_agrees
>>> assert_agrees("panda")                       # vs Pinocchio, 64 configurations
>>> assert_agrees("my_robot.urdf", peers=("pinocchio", "pytorch-kinematics"))

It raises ``AssertionError`` naming the worst disagreement. The harness is
the top-level ``validation`` package (installed with finite-screw); the peers
it compares against come with ``pip install 'finite-screw[validation]'``.
"""

from __future__ import annotations

__all__ = ["assert_agrees", "run_validation"]


def _harness():
    try:
        import validation  # the top-level package, not this module
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "finite_screw.validation needs the 'validation' package shipped with "
            "finite-screw and its peers: pip install 'finite-screw[validation]'"
        ) from exc
    return validation


def assert_agrees(urdf_or_name, peers=("pinocchio",), configs: int = 64, seed: int = 0,
                  fk_tol: float = 1e-10, jac_tol: float = 1e-9, mimic: str = "both"):
    """Raise ``AssertionError`` unless finite-screw agrees with ``peers``.

    See ``validation.harness.assert_agrees``; returns its ``Result``.
    """
    return _harness().assert_agrees(urdf_or_name, peers=peers, configs=configs, seed=seed,
                                    fk_tol=fk_tol, jac_tol=jac_tol, mimic=mimic)


def run_validation(*args, **kwargs):
    """``validation.run_validation`` (see there)."""
    return _harness().run_validation(*args, **kwargs)
