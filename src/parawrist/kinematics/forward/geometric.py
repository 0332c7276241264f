"""The paper's geometric forward kinematics (§4.1): a scan of the three circles.

Sphere S_p (centre P, radius rp) meets sphere S_i (centre A_i, radius d_i) in the
circle C_i of possible positions of B_i.  Points ``c_1, c_2, c_3`` on the three
circles are a solution when their pairwise distances are those of the
platform triangle (``|B_i B_j| = sqrt(3) rp``).  The paper checks this "for
every point in each circle (given a step size)".

Here each circle is sampled at the step.  For every sample of C_1 the scan
walks all samples of C_2 (and of C_3) and keeps the places where the distance
to the C_1 point crosses ``sqrt(3) rp``, linearly interpolated (``O(n^2)``
distance checks per leg set, ``n = 2 pi / step``).  The crossings on C_2 and C_3
are labelled by the side of the plane through P, A_2 (A_3) and the C_1 point they
lie on, which follows them continuously along C_1.  The third distance cannot
exceed ``sqrt(3) rp`` there (both points lie on one circle of chord at most
``sqrt(3) rp``), so a solution is a local minimum of the mismatch that reaches
zero.  Each such minimum is refined by Newton on SO(3) and verified, so the scan
returns only true modes, and every mode unless two lie within about one step
of each other on C_1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..._core import newton
from ..._validate import as_legs, instance_of, integer, real_number
from ...design import Design, as_design
from ...rotations import euler_from_matrix_unchecked, rotation_angle
from ...tolerances import FK_SCAN_MIN_STEP
from .circles import circles, platform_rotation
from .result import NewtonOptions

__all__ = ["GeometricResult", "fk_geometric"]

_DEFAULT = NewtonOptions()
_MIN_GATE = 5.0  # a local minimum of g below 5 * step (rad) is refined; Newton then verifies it
_MAX_SCAN_STEP = float(np.radians(30.0))  # coarser: the scan misses modes (rad)


@dataclass(frozen=True)
class GeometricResult:
    """Solutions of the geometric scan for one leg set.

    Attributes
    ----------
    q : ndarray (n, 3), rad
        Every distinct mode found, sorted by yaw; ``n`` may be 0.
    residual : ndarray (n,), m
        Max-norm leg residual of each mode after refinement.
    step : float, rad
        The scan step on each circle.
    brackets : int
        Sign changes found by the scan (before refinement and de-duplication).
    reason : str
    """

    q: np.ndarray
    residual: np.ndarray
    step: float
    brackets: int
    reason: str


def _circle_points(kappa, rho, uh, f, g, t):
    """Points of one circle (unit sphere) at angles t (n,) -> (n, 3)."""
    return kappa * uh + rho * (np.cos(t)[:, None] * f + np.sin(t)[:, None] * g)


def _crossings(E1, Ej, uj, labels_out, chunk):
    """Where ``e1 . ej + 1/2`` changes sign along circle j, for every sample of circle 1.

    Returns ``(n1, 2, 3)`` crossing points (one per side label) and a validity mask (n1, 2).
    """
    n1, nj = E1.shape[0], Ej.shape[0]
    pts = np.zeros((n1, 2, 3))
    ok = np.zeros((n1, 2), dtype=bool)
    for s in range(0, n1, chunk):
        e1 = E1[s : s + chunk]
        f = e1 @ Ej.T + 0.5  # (c, nj): e1 . ej = -1/2  <=>  |B_1 B_j| = sqrt(3) rp
        fn = np.roll(f, -1, axis=1)
        cross = (f == 0.0) | (f * fn < 0.0)
        ci, cj = np.nonzero(cross)
        w = f[ci, cj] / np.where(f[ci, cj] != fn[ci, cj], f[ci, cj] - fn[ci, cj], 1.0)
        p = Ej[cj] + w[:, None] * (Ej[(cj + 1) % nj] - Ej[cj])
        p /= np.linalg.norm(p, axis=1)[:, None]
        side = np.einsum("ij,ij->i", np.cross(uj, e1[ci]), p) >= 0.0
        lab = side.astype(int)
        pts[s + ci, lab] = p
        ok[s + ci, lab] = True
    return pts, ok


def fk_geometric(
    design: Design, legs: ArrayLike, *, step: float = np.radians(1.0), options: NewtonOptions = _DEFAULT, chunk: int = 256
) -> GeometricResult:
    """All assembly modes by the paper's circle-intersection scan (§4.1).

    Parameters
    ----------
    design : Design
    legs : array_like, shape (3,), m
    step : float, rad
        Sampling step on each circle (the paper's "step size"); work grows as ``step^-2``.
    options : NewtonOptions
        Refinement of each bracket.
    chunk : int
        C_1 samples processed at once (bounds memory to ``chunk * 2 pi / step`` floats).

    Returns
    -------
    GeometricResult
        ``q`` is empty when no mode is found (which includes leg sets that
        cannot be assembled: a circle is empty when a leg cannot reach the platform sphere).
    """
    as_design(design)
    instance_of("options", options, NewtonOptions)
    legs = as_legs(legs)
    if legs.shape != (3,):
        raise ValueError(f"legs: expected one leg set of shape (3,), got {legs.shape}")
    # the scan is O(step^-2): below FK_SCAN_MIN_STEP it would run for minutes
    step = real_number("step", step)
    if not FK_SCAN_MIN_STEP <= step <= _MAX_SCAN_STEP:
        why = (f" (a scan at {step:.3g} rad makes (2 pi / step)^2 = {(2 * np.pi / step) ** 2:.3g} distance checks, "
               f"{(2 * np.pi / FK_SCAN_MIN_STEP) ** 2:.2g} at the bound)" if 0.0 < step < FK_SCAN_MIN_STEP else "")
        raise ValueError(f"step: must lie in [{FK_SCAN_MIN_STEP:g}, {_MAX_SCAN_STEP:g}] rad{why}, got {step:g}")
    chunk = integer("chunk", chunk, 1)
    uh, kappa, rho, f, g = circles(design, legs[None])
    kappa, rho = kappa[0], rho[0]
    if np.any(np.abs(kappa) > 1.0):
        bad = int(np.argmax(np.abs(kappa) > 1.0))
        return GeometricResult(np.zeros((0, 3)), np.zeros(0), float(step), 0,
                               f"leg {bad + 1} cannot reach the platform sphere: circle C_{bad + 1} is empty")
    n = max(int(np.ceil(2.0 * np.pi / step)), 8)
    t = 2.0 * np.pi * np.arange(n) / n
    E = [_circle_points(kappa[i], rho[i], uh[i], f[i], g[i], t) for i in range(3)]
    P2, ok2 = _crossings(E[0], E[1], uh[1], None, int(chunk))
    P3, ok3 = _crossings(E[0], E[2], uh[2], None, int(chunk))
    # Third distance for every side combination: g = e2 . e3 + 1/2.  Both points lie on the
    # circle e . e1 = -1/2 (angular radius 120 deg), whose widest chord is sqrt(3): so g >= 0
    # and a solution is a zero *minimum* of g (a tangency), not a sign change.  Brackets are
    # the local minima of g along C_1 below a threshold that shrinks with the step.
    gval = np.einsum("nid,njd->nij", P2, P3) + 0.5  # (n, 2, 2)
    valid = ok2[:, :, None] & ok3[:, None, :]
    big = np.where(valid, gval, np.inf)
    gp, gn = np.roll(big, 1, axis=0), np.roll(big, -1, axis=0)
    br = valid & (big <= gp) & (big < gn) & (big < _MIN_GATE * step)
    ii, j2, j3 = np.nonzero(br)
    if ii.size == 0:
        return GeometricResult(np.zeros((0, 3)), np.zeros(0), float(step), 0, "no solution found by the scan")
    e1 = E[0][ii]
    e2 = P2[ii, j2]
    Rs = np.ascontiguousarray(platform_rotation(design, e1, e2))
    conv = np.empty(len(Rs), dtype=np.bool_)
    res = np.empty(len(Rs))
    newton.polish_batch(Rs, np.ascontiguousarray(np.broadcast_to(legs, (len(Rs), 3))), design.packed_geometry,
                        options.packed, conv, res)
    kept: list[int] = []
    for k in np.flatnonzero(conv):
        if all(rotation_angle(Rs[k], Rs[j]) > 1e-7 for j in kept):
            kept.append(int(k))
    q = euler_from_matrix_unchecked(Rs[kept]) if kept else np.zeros((0, 3))
    order = np.argsort(q[:, 2], kind="stable")
    return GeometricResult(q[order], res[kept][order] if kept else np.zeros(0), float(step), int(ii.size),
                           f"{len(kept)} mode(s) from {ii.size} bracket(s)")
