"""Seeded, reproducible joint configurations, with the regime of each one.

A comparison on uniform samples alone would miss where kinematics codes
break: at the joint limits and at half-turns (the finite screw's quasi-vector
``2 tan(th/2) s`` is infinite at ``th = pi``, see docs/conventions.md, half-turns).
So :func:`sample` draws a mixture of regimes and records which regime each
configuration came from:

``zero``
    every joint at 0 (the home pose), the first configuration.
``limits``
    every joint at its lower or upper limit, chosen at random.
``half_turn``
    every joint whose range allows it at or near a half-turn (``±pi``,
    ``±(pi - 1e-9)``, ...); continuous joints at exactly ``±pi``; a
    floating joint at a half-turn quaternion (``qw = 0``); the other joints
    uniform.
``uniform``
    uniform within the limits.

Ranges: the URDF limits; ``±pi`` for continuous joints and for revolute
joints whose limits are missing or empty (``lower >= upper``); ``±1 m`` for a
prismatic joint without limits.  Floating and planar joints: positions in
``±1 m``, orientation uniform on SO(3) / the circle; ball joints uniform on
SO(3) (a half-turn quaternion, ``qw = 0``, in the half_turn regime).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .adapters.base import q_width

__all__ = ["REGIMES", "HALF_TURNS", "Samples", "joint_ranges", "sample"]

REGIMES = ("zero", "limits", "half_turn", "uniform")

# At and near the half-turn, from both sides.  1e-9 and 1e-12 away is where a
# plain quasi-vector loses ~1e-7 and ~1e-4 of accuracy (docs/conventions.md).
HALF_TURNS = np.array([np.pi, np.pi - 1e-12, np.pi - 1e-9, np.pi - 1e-6, np.pi - 1e-3])
HALF_TURNS = np.concatenate([HALF_TURNS, -HALF_TURNS])

# Share of each regime after the single zero configuration.
_MIX = {"limits": 0.15, "half_turn": 0.25, "uniform": 0.60}


@dataclass(frozen=True)
class Samples:
    """``Q (N, nq)`` in the canonical layout and the regime of each row."""

    Q: np.ndarray
    regimes: tuple[str, ...]
    seed: int

    def __len__(self) -> int:
        return len(self.regimes)


def joint_ranges(joint_types, lower, upper):
    """Per scalar joint: the ``(lo, hi)`` range the sampler draws from.

    Returns two ``(nq,)`` arrays.  Floating and planar coordinates get the
    ``±1 m`` box for positions (their rotations are drawn separately).
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    lo, hi = np.empty_like(lower), np.empty_like(upper)
    k = 0
    for kind in joint_types:
        w = q_width(kind)
        a, b = lower[k:k + w], upper[k:k + w]
        bad = ~(np.isfinite(a) & np.isfinite(b) & (a < b))
        if kind in ("revolute", "continuous"):
            default = np.pi
        else:  # prismatic, and the positions of floating / planar joints
            default = 1.0
        if kind in ("continuous", "floating", "planar", "ball"):
            bad[:] = True  # their URDF limits do not bound a rotation
        lo[k:k + w] = np.where(bad, -default, a)
        hi[k:k + w] = np.where(bad, default, b)
        k += w
    return lo, hi


def _random_quaternions(rng, n):
    """Uniform on SO(3): normalised 4D Gaussians, as ``(qx, qy, qz, qw)``."""
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def sample(joint_types, lower, upper, n: int, seed: int) -> Samples:
    """``n`` configurations drawn from the regime mixture, reproducibly.

    The same ``(joint layout, n, seed)`` always gives the same configurations.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    lo, hi = joint_ranges(joint_types, lower, upper)
    nq = len(lo)

    # Regime of every row: one zero pose, then the mixture in shuffled order.
    counts = {r: int(round(share * (n - 1))) for r, share in _MIX.items()}
    counts["uniform"] = (n - 1) - counts["limits"] - counts["half_turn"]
    rest = np.array(sum(([r] * c for r, c in counts.items()), []), dtype=object)
    rng.shuffle(rest)
    regimes = ("zero",) + tuple(rest)

    Q = rng.uniform(lo, hi, size=(n, nq))
    Q[0] = 0.0
    is_limits = np.array([r == "limits" for r in regimes])
    is_half = np.array([r == "half_turn" for r in regimes])

    # limits: each coordinate at its lower or its upper bound.
    pick = rng.integers(0, 2, size=(n, nq)).astype(bool)
    Q[is_limits] = np.where(pick, hi, lo)[is_limits]

    k = 0
    for kind in joint_types:
        w = q_width(kind)
        if kind in ("revolute", "continuous"):
            if kind == "continuous":
                near = np.array([np.pi, -np.pi])
            else:  # only the values the joint can reach
                near = HALF_TURNS[(HALF_TURNS >= lo[k]) & (HALF_TURNS <= hi[k])]
            if len(near):
                Q[is_half, k] = rng.choice(near, size=int(is_half.sum()))
        elif kind == "planar":  # x, y, theta
            Q[:, k + 2] = rng.uniform(-np.pi, np.pi, size=n)
            Q[0, k + 2] = 0.0
            Q[is_half, k + 2] = rng.choice([np.pi, -np.pi], size=int(is_half.sum()))
        elif kind == "floating":  # x y z qx qy qz qw
            quat = _random_quaternions(rng, n)
            axis = rng.standard_normal((n, 3))
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            quat[is_half] = np.concatenate([axis, np.zeros((n, 1))], axis=1)[is_half]
            quat[0] = [0.0, 0.0, 0.0, 1.0]
            Q[:, k + 3:k + 7] = quat
        elif kind == "ball":  # qx qy qz qw
            quat = _random_quaternions(rng, n)
            axis = rng.standard_normal((n, 3))
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            quat[is_half] = np.concatenate([axis, np.zeros((n, 1))], axis=1)[is_half]
            quat[0] = [0.0, 0.0, 0.0, 1.0]
            Q[:, k:k + 4] = quat
        k += w
    return Samples(Q=Q, regimes=regimes, seed=seed)
