"""All assembly modes at once: the degree-8 univariate polynomial of the spherical wrist.

Innocenti & Parenti-Castelli (1993) showed that a fully parallel spherical
wrist with three S-P-S legs has at most 8 assembly modes: each leg gives a
constraint ``a_i^T R b_i = c_i`` linear in R, i.e. three quadrics in the
quaternion, which meet in at most 8 rotations.  This module eliminates the
unknowns in a way adapted to this wrist:

* With ``e_i = R b_i^P / rp`` (unit vectors from P towards B_i), leg i reads
  ``e_i . u_i = k_i`` with ``u_i = p - a_i`` and
  ``k_i = (d_i^2 - |u_i|^2 - rp^2) / (2 rp)``: ``e_i`` lies on a circle C_i of
  the unit sphere.
* The platform joints are 120 deg apart, so ``e_1 . e_2 = -1/2`` and
  ``e_3 = -(e_1 + e_2)``.
* Parametrise ``e_1`` by the angle t on C_1 and ``e_2`` by ``(cos s, sin s)`` on C_2.
  Given t, the two remaining equations (``e_1 . e_2 = -1/2`` and leg 3) are linear
  in ``(cos s, sin s)``: ``A(t) [cos s, sin s]^T = r(t)``.  The solution lies on
  the unit circle iff  ``N_1(t)^2 + N_2(t)^2 - D(t)^2 = 0`` (Cramer's rule), a
  trigonometric polynomial of degree 4 in t, i.e. with ``z = exp(i t)`` the
  univariate polynomial ``z^4 P(z)`` of degree 8.  Its roots on the unit circle
  are the real assembly modes.

The coefficients come exactly from a 16-point FFT of P(t); the roots from the
eigenvalues of the companion matrices (batched); each candidate rotation is
then polished by Newton on SO(3) to machine precision and verified, so nothing
spurious is returned.
"""

from __future__ import annotations

import numpy as np

from ..._core import newton
from ..._core import single as _single
from ..._core.single import MODE_DEGENERATE, MODE_NFFT, MODE_SAME, MODE_SLACK, MODE_UNIT_GATE
from ..._validate import as_legs, instance_of, vec3_or_none
from ...design import Design, as_design
from ...errors import NoAssemblyError
from ...rotations import euler_from_matrix_unchecked, rotation_angle
from .circles import circles, platform_rotation
from .result import AssemblyModes, NewtonOptions

__all__ = ["fk_all", "fk_all_batch", "mode_polynomial"]

_DEFAULT = NewtonOptions()
# the thresholds are shared with the single-state kernel (_core.single), which must agree with this path
_NFFT = MODE_NFFT
_UNIT_GATE = MODE_UNIT_GATE  # |z| within 1 +- this is a candidate; Newton then decides
_SAME_MODE = MODE_SAME  # rad: two polished rotations closer than this are one mode


def _e1(uh, kappa, rho, f, g, t):
    """Points of circle C_1 at angles ``t`` (N, M) -> (N, M, 3)."""
    return (
        kappa[:, 0, None, None] * uh[0]
        + rho[:, 0, None, None] * (np.cos(t)[..., None] * f[0] + np.sin(t)[..., None] * g[0])
    )


def _linear_system(uh, kappa, rho, f, g, e1):
    """Coefficients of ``a_j cos s + b_j sin s = r_j`` (j = 1: e1.e2 = -1/2, j = 2: leg 3)."""
    c2 = kappa[:, 1, None, None] * uh[1]  # (N, 1, 3)
    r2 = rho[:, 1, None]
    a1 = r2 * (e1 @ f[1])
    b1 = r2 * (e1 @ g[1])
    r1 = -0.5 - np.sum(e1 * c2, axis=-1)
    a2 = r2 * (f[1] @ uh[2])
    b2 = r2 * (g[1] @ uh[2])
    rr2 = -kappa[:, 2, None] - e1 @ uh[2] - np.sum(c2 * uh[2], axis=-1)
    return a1, b1, r1, np.broadcast_to(a2, a1.shape), np.broadcast_to(b2, a1.shape), rr2


def mode_polynomial(design: Design, legs) -> np.ndarray:
    """Coefficients of the degree-8 assembly-mode polynomial ``z^4 P(z)``.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (N, 3) or (3,), m

    Returns
    -------
    coeffs : ndarray, shape (N, 9) complex
        Highest power first (``numpy.roots`` order).  Roots with ``|z| = 1`` are the
        real assembly modes, ``t = arg z`` the angle of B_1 on its circle.
    """
    as_design(design)
    legs = np.atleast_2d(as_legs(legs))  # as_legs caps them at MAX_LEG: the quartic coefficients stay finite
    uh, kappa, rho, f, g = circles(design, legs)
    return _coefficients(uh, kappa, rho, f, g)


def _coefficients(uh, kappa, rho, f, g):
    n = kappa.shape[0]
    t = np.broadcast_to(2.0 * np.pi * np.arange(_NFFT) / _NFFT, (n, _NFFT))
    e1 = _e1(uh, kappa, rho, f, g, t)
    a1, b1, r1, a2, b2, r2 = _linear_system(uh, kappa, rho, f, g, e1)
    N1 = r1 * b2 - r2 * b1
    N2 = a1 * r2 - a2 * r1
    D = a1 * b2 - a2 * b1
    P = N1 * N1 + N2 * N2 - D * D
    c = np.fft.fft(P, axis=1) / _NFFT  # c[k] = coefficient of exp(i k t), k = 0..4, and c[-k]
    # z^4 P(z) = sum_{k=-4..4} c_k z^(k+4); highest power first.
    idx = [4, 3, 2, 1, 0, -1, -2, -3, -4]
    return c[:, idx]


def _roots(coeffs: np.ndarray) -> np.ndarray:
    """Roots of each row of ``coeffs`` (N, 9), padded with inf where the degree drops."""
    n = coeffs.shape[0]
    roots = np.full((n, 8), np.inf, dtype=complex)
    scale = np.max(np.abs(coeffs), axis=1)
    scale = np.where(scale > 0.0, scale, 1.0)
    regular = np.abs(coeffs[:, 0]) > MODE_DEGENERATE * scale
    if regular.any():
        cr = coeffs[regular]
        comp = np.zeros((cr.shape[0], 8, 8), dtype=complex)
        comp[:, 0, :] = -cr[:, 1:] / cr[:, :1]
        comp[:, np.arange(1, 8), np.arange(7)] = 1.0
        roots[regular] = np.linalg.eigvals(comp)
    for k in np.flatnonzero(~regular):  # degenerate leading term (rare): strip it row by row
        row = coeffs[k] / scale[k]
        row = np.where(np.abs(row) > 1e-12, row, 0.0)
        if np.any(row != 0.0):
            r = np.roots(row)
            roots[k, : r.size] = r
    return roots


def _candidate_rotations(design: Design, uh, kappa, rho, f, g, t, order=(0, 1, 2)):
    """Rotations built from the angle ``t`` (N, M) of B_1 on its circle: (N, M, 3, 3)."""
    e1 = _e1(uh, kappa, rho, f, g, t)
    a1, b1, r1, a2, b2, r2 = _linear_system(uh, kappa, rho, f, g, e1)
    # Each equation alone gives two angles s; keep the one of four that best fits both.
    cands = []
    for aa, bb, rr in ((a1, b1, r1), (a2, b2, r2)):
        hh = np.hypot(aa, bb)
        phi = np.arctan2(bb, aa)
        w = np.arccos(np.clip(rr / np.where(hh > 0, hh, 1.0), -1.0, 1.0))
        cands += [phi + w, phi - w]
    s = np.stack(cands, axis=-1)  # (N, M, 4)
    cs, ss = np.cos(s), np.sin(s)
    err = (a1[..., None] * cs + b1[..., None] * ss - r1[..., None]) ** 2 + (
        a2[..., None] * cs + b2[..., None] * ss - r2[..., None]
    ) ** 2
    best = np.take_along_axis(s, np.argmin(err, axis=-1)[..., None], axis=-1)[..., 0]
    e2 = kappa[:, 1, None, None] * uh[1] + rho[:, 1, None, None] * (
        np.cos(best)[..., None] * f[1] + np.sin(best)[..., None] * g[1]
    )
    return platform_rotation(design, e1, e2, order)


def fk_all_batch(design: Design, legs, *, options: NewtonOptions = _DEFAULT) -> AssemblyModes:
    """Every real assembly mode of each leg set, by the degree-8 polynomial.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (N, 3) or (3,), m
    options : NewtonOptions
        Polishing settings (``tol`` decides what counts as a mode).

    Returns
    -------
    AssemblyModes
        Padded to 8 modes per leg set; ``count`` is 0 where a leg set cannot be
        assembled (a leg that cannot reach the platform sphere, or no real root).
    """
    as_design(design)
    instance_of("options", options, NewtonOptions)
    legs = np.atleast_2d(as_legs(legs))
    if legs.ndim != 2:
        raise ValueError(f"legs: expected shape (N, 3), got {legs.shape}")
    n = legs.shape[0]
    # A leg longer than |p - a_i| + rp (or shorter than ||p - a_i| - rp|) cannot reach the platform
    # sphere; such rows (even absurd ones, 1e308 m) are no assembly, before any squaring overflows.
    nu = np.linalg.norm(design.p - design.a, axis=1)
    slack = MODE_SLACK * (nu + design.rp)
    possible = np.all((legs <= nu + design.rp + slack) & (legs >= np.abs(nu - design.rp) - slack), axis=1)
    if not possible.all():
        out = AssemblyModes(q=np.zeros((n, 8, 3)), count=np.zeros(n, dtype=np.int64),
                            valid=np.zeros((n, 8), dtype=bool), residual=np.zeros((n, 8)))
        if possible.any():
            sub = fk_all_batch(design, legs[possible], options=options)
            out.q[possible], out.count[possible] = sub.q, sub.count
            out.valid[possible], out.residual[possible] = sub.valid, sub.residual
        return out
    # The elimination parametrises circles C_1 and C_2; a circle shrunk to a point (a leg at
    # its reach limit, d_i = |p - a_i| +- rp) makes P(t) vanish identically.  So each leg set
    # is relabelled cyclically to put its smallest circle last (C_3 enters only linearly).
    _, kappa0, rho0, _, _ = circles(design, legs)
    # every leg sphere meets the platform sphere (with rounding slack: Newton then verifies)
    reach = np.all(np.abs(kappa0) <= 1.0 + MODE_SLACK, axis=1)
    last = np.argmin(rho0, axis=1)
    Rc = np.zeros((n, 8, 3, 3))
    cand = np.zeros((n, 8), dtype=bool)
    for shift in range(3):
        rows = np.flatnonzero(last == (shift + 2) % 3)
        if rows.size == 0:
            continue
        order = ((shift) % 3, (shift + 1) % 3, (shift + 2) % 3)
        uh, kappa, rho, f, g = circles(design, legs[rows], order)
        roots = _roots(_coefficients(uh, kappa, rho, f, g))
        c = reach[rows, None] & (np.abs(np.abs(roots) - 1.0) < _UNIT_GATE)
        t = np.where(c, np.angle(np.where(np.isfinite(roots), roots, 1.0)), 0.0)
        Rc[rows] = _candidate_rotations(design, uh, kappa, rho, f, g, t, order)
        cand[rows] = c
    Rflat = np.ascontiguousarray(Rc.reshape(-1, 3, 3))
    Lflat = np.ascontiguousarray(np.repeat(legs, 8, axis=0))
    conv = np.zeros(n * 8, dtype=np.bool_)
    res = np.zeros(n * 8)
    sel = np.flatnonzero(cand.ravel())
    if sel.size:
        Rs = np.ascontiguousarray(Rflat[sel])
        c_sel = np.empty(sel.size, dtype=np.bool_)
        r_sel = np.empty(sel.size)
        newton.polish_batch(Rs, np.ascontiguousarray(Lflat[sel]), design.packed_geometry, options.packed,
                            c_sel, r_sel)
        Rflat[sel] = Rs
        conv[sel] = c_sel
        res[sel] = r_sel
    ok = (conv & cand.ravel()).reshape(n, 8)
    Rp = Rflat.reshape(n, 8, 3, 3)
    q_all = euler_from_matrix_unchecked(Rp)
    res = res.reshape(n, 8)

    q_out = np.zeros((n, 8, 3))
    r_out = np.zeros((n, 8))
    count = np.zeros(n, dtype=np.int64)
    # Deduplicate (a near-double root gives two candidates that polish to one mode).
    dist = rotation_angle(Rp[:, :, None], Rp[:, None, :])  # (N, 8, 8)
    for k in np.flatnonzero(ok.any(axis=1)):
        kept: list[np.intp] = []
        for j in np.flatnonzero(ok[k]):
            if all(dist[k, j, i] > _SAME_MODE for i in kept):
                kept.append(j)
        qs = q_all[k, kept]
        perm = np.lexsort((qs[:, 0], qs[:, 1], qs[:, 2]))
        m = len(kept)
        q_out[k, :m] = qs[perm]
        r_out[k, :m] = res[k, kept][perm]
        count[k] = m
    valid = np.arange(8)[None, :] < count[:, None]
    return AssemblyModes(q=q_out, count=count, valid=valid, residual=r_out)


def fk_all(design: Design, legs, *, options: NewtonOptions = _DEFAULT) -> np.ndarray:
    """Every real assembly mode of one set of leg lengths.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (3,), m

    Returns
    -------
    modes : ndarray, shape (n, 3), rad
        ``[roll, pitch, yaw]`` of each mode (``1 <= n <= 8``), pitch in
        ``[-pi/2, pi/2]``, roll and yaw in ``(-pi, pi]``, sorted by yaw.

    Raises
    ------
    NoAssemblyError
        If the wrist cannot be assembled with these legs.

    One compiled call (``_core.single.fk_all_one``: the same elimination, roots and Newton
    polish as :func:`fk_all_batch`); the modes agree with the batch's to ~1e-11 rad.  Input the
    kernel does not answer (bad legs, no assembly, a degenerate polynomial) takes the batch path.
    """
    if type(design) is Design and type(options) is NewtonOptions:
        x = vec3_or_none(legs)
        if x is not None:
            q = np.empty((8, 3))
            res = np.empty(8)
            n = _single.fk_all_one(x, design.packed_geometry, design.rp, options.packed, q, res)
            if n > 0:
                return q[:n].copy()
    as_design(design)
    instance_of("options", options, NewtonOptions)
    legs = as_legs(legs)
    if legs.shape != (3,):
        raise ValueError(f"legs: fk_all takes one leg set of shape (3,), got {legs.shape}; use fk_all_batch")
    modes = fk_all_batch(design, legs[None], options=options)
    if modes.count[0] == 0:
        raise NoAssemblyError(
            f"legs {legs.tolist()} m have no real assembly for design {design.name!r}: "
            "no orientation of the platform gives these lengths"
        )
    return modes.modes(0)
