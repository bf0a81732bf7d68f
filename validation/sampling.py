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

__all__ = ["REGIMES", "HALF_TURNS", "Samples", "joint_ranges", "sample", "TEST_REGIMES", "sample_regime",
           "rotary_range"]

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


# --------------------------------------------------------------------------
# Per-row regimes for tests: one regime for the whole batch, a caller's rng.

#: The regimes of :func:`sample_regime` (the tests parametrize over them).
TEST_REGIMES = ("uniform", "special", "near_identity")
SPECIAL_ANGLES = (np.pi / 2, -np.pi / 2, np.pi, -np.pi)


def rotary_range(joint_type: str, lower: float, upper: float) -> tuple[float, float]:
    """Where :func:`sample_regime` draws a 1-DoF joint: its limits, cut to two turns
    (revolute) or 2 m (prismatic); continuous joints in ``[-pi, pi]``."""
    if joint_type == "continuous":
        return -np.pi, np.pi
    cap = 2 * np.pi if joint_type == "revolute" else 2.0
    return max(lower, -cap), min(upper, cap)


def _random_quaternion(rng) -> np.ndarray:
    x = rng.normal(size=4)
    return x / np.linalg.norm(x)


def _special_quaternion(rng) -> np.ndarray:
    """A quarter- or half-turn (w = 0) about a coordinate or a random axis, xyzw."""
    axis = np.eye(3)[rng.integers(3)] if rng.random() < 0.5 else rng.normal(size=3)
    axis = axis / np.linalg.norm(axis) * (1 if rng.random() < 0.5 else -1)
    angle = rng.choice(SPECIAL_ANGLES)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def sample_regime(joint_types, lower, upper, n: int, rng, regime: str = "uniform",
                  pairs=()) -> np.ndarray:
    """``n`` configurations ``(n, nq)`` of one regime, from the caller's ``rng``.

    ``uniform``: uniform within :func:`rotary_range`. ``special``: the same,
    then each rotary joint set with probability 1/2 to one of ``±pi/2, ±pi``
    that its limits allow, floating and ball joints to quarter/half-turn
    quaternions, and in every other configuration one of ``pairs`` (``(q index
    a, q index b, sign)`` of two parallel rotary joints, b below a) made to sum
    to a half-turn, ``q_a + sign q_b = ±pi``. ``near_identity``: every value
    ~1e-8.
    """
    if regime not in TEST_REGIMES:
        raise ValueError(f"regime must be one of {TEST_REGIMES}, got {regime!r}")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    starts = np.concatenate([[0], np.cumsum([q_width(t) for t in joint_types])]).astype(int)
    kinds = {int(k): t for k, t in zip(starts[:-1], joint_types)}
    nq = int(starts[-1])
    Q = np.zeros((n, nq))
    pairs = list(pairs) if regime == "special" else []
    for row in range(n):
        q = Q[row]
        for k, kind in kinds.items():
            if kind in ("floating", "ball"):
                o = 3 if kind == "floating" else 0  # where the quaternion starts
                if regime == "near_identity":
                    q[k:k + o + 4] = np.concatenate([1e-8 * rng.normal(size=o),
                                                     [0, 0, 0, 1] + 1e-8 * rng.normal(size=4)])
                    q[k + o:k + o + 4] /= np.linalg.norm(q[k + o:k + o + 4])
                else:
                    quat = (_special_quaternion(rng) if (regime == "special" and rng.random() < 0.5)
                            else _random_quaternion(rng))
                    q[k:k + o + 4] = np.concatenate([rng.uniform(-1, 1, o), quat])
            elif kind == "planar":
                if regime == "near_identity":
                    q[k:k + 3] = 1e-8 * rng.normal(size=3)
                else:
                    th = (rng.choice(SPECIAL_ANGLES) if (regime == "special" and rng.random() < 0.5)
                          else rng.uniform(-np.pi, np.pi))
                    q[k:k + 3] = rng.uniform(-1, 1), rng.uniform(-1, 1), th
            else:
                lo, hi = rotary_range(kind, lower[k], upper[k])
                if regime == "near_identity":
                    q[k] = np.clip(1e-8 * rng.normal(), lo, hi)
                    continue
                q[k] = rng.uniform(lo, hi)
                if regime == "special" and kind != "prismatic" and rng.random() < 0.5:
                    fits = [a for a in SPECIAL_ANGLES if lo <= a <= hi]
                    if fits:
                        q[k] = rng.choice(fits)
        if pairs and row % 2 == 0:
            a, b, sign = pairs[rng.integers(len(pairs))]
            lo_a, hi_a = rotary_range(kinds[a], lower[a], upper[a])
            lo_b, hi_b = rotary_range(kinds[b], lower[b], upper[b])
            for target in rng.permutation([np.pi, -np.pi]):
                # q_a + sign q_b = target with both within limits: q_a in
                # [lo_a, hi_a] and in target - sign [lo_b, hi_b].
                ends = sorted((target - sign * lo_b, target - sign * hi_b))
                lo, hi = max(lo_a, ends[0]), min(hi_a, ends[1])
                if lo <= hi:
                    q[a] = rng.uniform(lo, hi)
                    q[b] = sign * (target - q[a])
                    break
    return Q
