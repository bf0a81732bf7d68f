"""Closed forms of the mechanisms in robots/mechanisms/ (docs/mechanisms.md), independent of
the assembly they check.

Each function takes plain numbers (joint values, a platform's pose) and the
parameters written in the model file's header comment; none calls the
library. tests/test_mechanisms_closed_forms.py and the closed-loop sweep
(validation/closed_loops.py) both use them:

- the planar four-bar: Freudenstein's equation ``K1 cos th4 - K2 cos th2 + K3
  = cos(th2 - th4)`` and its open branch ``th4(th2)``;
- the Bennett linkage: ``tan(th1/2) tan(th2/2) = sin((b+a)/2) / sin((b-a)/2)``
  with ``th3 = -th1``, ``th4 = -th2``;
- the Delta: the platform centre as the lower intersection of three spheres;
- the 3-PRS: the legs' planes (``R_12 = R_21`` and the parasitic translation)
  and the slides' inverse kinematics;
- the 6-UPS Stewart platform: its leg lengths (inverse kinematics).
"""

from __future__ import annotations

import numpy as np

#: The arms' (and legs') directions about z: 0, 120 and 240 degrees.
PHI = (0.0, 2 * np.pi / 3, 4 * np.pi / 3)

#: Parameters of the files' header comments.
FOURBAR = dict(a=1.0, b=3.0, c=2.5, d=3.0)
BENNETT = dict(alpha=np.pi / 6, beta=np.pi / 3)
DELTA = dict(Rb=0.2, La=0.25, Lf=0.6, rp=0.05)
PRS3 = dict(Rb=0.3, L=0.4, rp=0.15)
STEWART_B = [0.5 * np.array([np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a)), 0])
             for a in (-10, 10, 110, 130, 230, 250)]
STEWART_P = [0.3 * np.array([np.cos(np.deg2rad(a)), np.sin(np.deg2rad(a)), 0])
             for a in (-50, 50, 70, 170, 190, -70)]
STEWART_HOME = np.array([0.0, 0.0, 0.6])  # the platform centre in the file's configuration


def angle_diff(a, b) -> np.ndarray:
    """``|a - b|`` wrapped to ``[0, pi]``."""
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def freudenstein(th2, th4, a=1.0, b=3.0, c=2.5, d=3.0) -> tuple[np.ndarray, np.ndarray]:
    """``(residual, branch)``: Freudenstein's equation's residual at crank ``th2``, rocker
    ``th4``, and the rocker angle of the open branch at ``th2``."""
    th2, th4 = np.asarray(th2, float), np.asarray(th4, float)
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    residual = K1 * np.cos(th4) - K2 * np.cos(th2) + K3 - np.cos(th2 - th4)
    A, B, C = np.cos(th2) - K1, np.sin(th2), K3 - K2 * np.cos(th2)
    branch = np.arctan2(B, A) - np.arccos(C / np.hypot(A, B))
    return residual, branch


def bennett_ratio(alpha=np.pi / 6, beta=np.pi / 3) -> float:
    """Bennett's constant ``tan(th1/2) tan(th2/2)``."""
    return float(np.sin((beta + alpha) / 2) / np.sin((beta - alpha) / 2))


def bennett_errors(t1, t2, t3, t4, alpha=np.pi / 6, beta=np.pi / 3) -> dict:
    """The relative error of the tan-relation and the angle errors of ``th3 = -th1``,
    ``th4 = -th2``."""
    K = bennett_ratio(alpha, beta)
    return {"tan_relation": np.abs(np.tan(np.asarray(t1) / 2) * np.tan(np.asarray(t2) / 2) / K - 1),
            "th1+th3": angle_diff(np.asarray(t1) + t3, 0), "th2+th4": angle_diff(np.asarray(t2) + t4, 0)}


def delta_fk(theta, Rb=0.2, La=0.25, Lf=0.6, rp=0.05) -> np.ndarray:
    """The Delta platform's centre for hip angles ``theta`` (3,): the lower intersection of
    three spheres (radius Lf) centred on the elbows moved in by the platform radius."""
    c = np.array([(Rb + La * np.cos(t) - rp) * np.array([np.cos(p), np.sin(p), 0]) + [0, 0, -La * np.sin(t)]
                  for t, p in zip(theta, PHI)])
    # trilateration: subtract the first sphere from the others -> a line, then the sphere
    A = 2 * (c[1:] - c[0])
    b = np.sum(c[1:] ** 2, 1) - np.sum(c[0] ** 2)
    x0 = np.linalg.lstsq(A, b, rcond=None)[0]
    n = np.cross(A[0], A[1])
    n /= np.linalg.norm(n)
    x0 = x0 - n * np.dot(x0 - c[0], n)
    d = x0 - c[0]
    s = np.roots([1.0, 2 * np.dot(d, n), np.dot(d, d) - Lf ** 2])
    pts = [x0 + si.real * n for si in s]
    return min(pts, key=lambda p: p[2])


def prs3_errors(R, p, heights, Rb=0.3, L=0.4, rp=0.15) -> dict:
    """A 3-PRS platform pose ``(R (3, 3), p (3,))`` against the legs' planes and the
    slides' inverse kinematics at ``heights`` (3,): ``R_12 - R_21`` (ZYZ Euler angles with
    ``psi = -phi``), the parasitic translation ``p . t_i + rp (R u_i) . t_i`` and the
    inverse kinematics' slide errors."""
    t = np.array([[-np.sin(f), np.cos(f), 0] for f in PHI])
    u = np.array([[np.cos(f), np.sin(f), 0] for f in PHI])
    rhs = -rp * np.einsum("ij,ij->i", (R @ u.T).T, t)
    P = p + rp * (R @ u.T).T
    h = P[:, 2] + np.sqrt(L ** 2 - (Rb - np.einsum("ij,ij->i", P, u)) ** 2)
    return {"R12-R21": abs(R[0, 1] - R[1, 0]), "parasitic": np.abs(t[:, :2] @ p[:2] - rhs).max(),
            "inverse_kinematics": np.abs(h - np.asarray(heights)).max()}


def stewart_lengths(p, R) -> np.ndarray:
    """The six leg lengths ``|p + R P_i - B_i|`` (inverse kinematics)."""
    return np.array([np.linalg.norm(p + R @ P - B) for B, P in zip(STEWART_B, STEWART_P)])


def stewart_slides(p, R) -> np.ndarray:
    """The six slide values (leg lengths minus those of the file's configuration)."""
    return stewart_lengths(p, R) - stewart_lengths(STEWART_HOME, np.eye(3))
