"""Compiled feasibility kernel (numba): stroke, joint angles and collisions of one pose at a time.

Hand-written because every pose needs 18 exact segment-segment distances on a
few dozen numbers; vectorised NumPy would build dozens of (N, 3) temporaries per
distance and run an order of magnitude slower.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_JIT = dict(cache=True, nogil=True)


@nb.njit(**_JIT)
def segment_distance(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):
    """Exact closest distance between segments [P, Q] and [R, S] (Ericson, Real-Time Collision Detection §5.1.9).

    Handles parallel and degenerate (point) segments.
    """
    d10, d11, d12 = q0 - p0, q1 - p1, q2 - p2  # direction of segment 1
    d20, d21, d22 = s0 - r0, s1 - r1, s2 - r2  # direction of segment 2
    w0, w1, w2 = p0 - r0, p1 - r1, p2 - r2
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    eps = 1e-300
    if a <= eps and e <= eps:
        return math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            if den > 1e-14 * a * e:
                s = min(max((b * f - c * e) / den, 0.0), 1.0)
            else:  # parallel: any s works, take 0
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    x0 = w0 + s * d10 - t * d20
    x1 = w1 + s * d11 - t * d21
    x2 = w2 + s * d12 - t * d22
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@nb.njit(**_JIT)
def pose_check(roll, pitch, yaw, a, b, p, lims, seg):
    """The three conditions of paper §5 at one pose: ``(stroke_ok, angle_ok, clearance)``.

    ``lims`` = [d_min, d_max, cos(beta_base), cos(beta_platform), Lc, Lp, r_cyl,
    r_pis, r_mast]; ``seg`` is a (3, 4, 3) work array.  The clearance is the
    smallest surface gap (m, negative = interpenetration) over all tube pairs
    of different legs and all tube/mast pairs; no collision iff it is > 0.
    """
    dmin, dmax, cb1, cb2 = lims[0], lims[1], lims[2], lims[3]
    Lc, Lp, rc, rpis, rm = lims[4], lims[5], lims[6], lims[7], lims[8]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r00 = cy * cp
    r10 = sy * cp
    r20 = -sp
    r01 = cy * sp * sr - sy * cr
    r11 = sy * sp * sr + cy * cr
    r21 = cp * sr
    # platform normal R e_z
    n0 = cy * sp * cr + sy * sr
    n1 = sy * sp * cr - cy * sr
    n2 = cp * cr
    s_ok = True
    a_ok = True
    for i in range(3):
        bx = r00 * b[i, 0] + r01 * b[i, 1]
        by = r10 * b[i, 0] + r11 * b[i, 1]
        bz = r20 * b[i, 0] + r21 * b[i, 1]
        lx = p[0] + bx - a[i, 0]
        ly = p[1] + by - a[i, 1]
        lz = p[2] + bz - a[i, 2]
        d = math.sqrt(lx * lx + ly * ly + lz * lz)
        if d < dmin or d > dmax:
            s_ok = False
        ux, uy, uz = lx / d, ly / d, lz / d
        # alpha_ij <= beta_j  <=>  |n_j . s_i| >= cos(beta_j)   (paper §5 formula for alpha_ij)
        if abs(uz) < cb1 or abs(n0 * ux + n1 * uy + n2 * uz) < cb2:
            a_ok = False
        seg[i, 0, 0] = a[i, 0]
        seg[i, 0, 1] = a[i, 1]
        seg[i, 0, 2] = a[i, 2]
        seg[i, 1, 0] = a[i, 0] + Lc * ux
        seg[i, 1, 1] = a[i, 1] + Lc * uy
        seg[i, 1, 2] = a[i, 2] + Lc * uz
        t0 = d - Lp
        seg[i, 2, 0] = a[i, 0] + t0 * ux
        seg[i, 2, 1] = a[i, 1] + t0 * uy
        seg[i, 2, 2] = a[i, 2] + t0 * uz
        seg[i, 3, 0] = p[0] + bx
        seg[i, 3, 1] = p[1] + by
        seg[i, 3, 2] = p[2] + bz
    gap = 1e300
    for i in range(3):
        for j in range(i + 1, 3):
            for u in range(2):
                ru = rc if u == 0 else rpis
                for v in range(2):
                    rv = rc if v == 0 else rpis
                    dist = segment_distance(
                        seg[i, 2 * u, 0], seg[i, 2 * u, 1], seg[i, 2 * u, 2],
                        seg[i, 2 * u + 1, 0], seg[i, 2 * u + 1, 1], seg[i, 2 * u + 1, 2],
                        seg[j, 2 * v, 0], seg[j, 2 * v, 1], seg[j, 2 * v, 2],
                        seg[j, 2 * v + 1, 0], seg[j, 2 * v + 1, 1], seg[j, 2 * v + 1, 2],
                    )
                    g = dist - ru - rv
                    if g < gap:
                        gap = g
        for u in range(2):
            ru = rc if u == 0 else rpis
            dist = segment_distance(
                seg[i, 2 * u, 0], seg[i, 2 * u, 1], seg[i, 2 * u, 2],
                seg[i, 2 * u + 1, 0], seg[i, 2 * u + 1, 1], seg[i, 2 * u + 1, 2],
                0.0, 0.0, 0.0, p[0], p[1], p[2],
            )
            g = dist - ru - rm
            if g < gap:
                gap = g
    return s_ok, a_ok, gap


@nb.njit(**_JIT)
def feasible_batch(q, a, b, p, lims, stroke_ok, angle_ok, coll_ok, clearance):
    """:func:`pose_check` for each pose of ``q`` (N, 3)."""
    seg = np.empty((3, 4, 3))
    for k in range(q.shape[0]):
        s_ok, a_ok, gap = pose_check(q[k, 0], q[k, 1], q[k, 2], a, b, p, lims, seg)
        stroke_ok[k] = s_ok
        angle_ok[k] = a_ok
        coll_ok[k] = gap > 0.0
        clearance[k] = gap


@nb.njit(**_JIT)
def grid_ok(roll, pitch, yaw, a, b, p, lims, out):
    """Feasibility on the grid ``roll x pitch x yaw`` into ``out`` (nr, np, ny) bool."""
    seg = np.empty((3, 4, 3))
    for i in range(roll.size):
        for j in range(pitch.size):
            for k in range(yaw.size):
                s_ok, a_ok, gap = pose_check(roll[i], pitch[j], yaw[k], a, b, p, lims, seg)
                out[i, j, k] = s_ok and a_ok and gap > 0.0


@nb.njit(**_JIT)
def _ok(axis, x, a, b, p, lims, seg):
    r = x if axis == 0 else 0.0
    pt = x if axis == 1 else 0.0
    y = x if axis == 2 else 0.0
    s_ok, a_ok, gap = pose_check(r, pt, y, a, b, p, lims, seg)
    return s_ok and a_ok and gap > 0.0


@nb.njit(**_JIT)
def axis_limit(axis, sign, step, limit, refine_tol, a, b, p, lims, seg):
    """Walk one angle from home in direction ``sign`` by ``step`` until a condition fails.

    Returns the last feasible angle magnitude, refined by bisection to
    ``refine_tol`` between the last feasible and first infeasible sample when
    ``refine_tol > 0``; ``limit`` caps the walk; -1 if home itself is infeasible.
    """
    if not _ok(axis, 0.0, a, b, p, lims, seg):
        return -1.0
    x = 0.0
    while x + step <= limit:
        if not _ok(axis, sign * (x + step), a, b, p, lims, seg):
            if refine_tol > 0.0:
                lo, hi = x, x + step
                while hi - lo > refine_tol:
                    mid = 0.5 * (lo + hi)
                    if _ok(axis, sign * mid, a, b, p, lims, seg):
                        lo = mid
                    else:
                        hi = mid
                return lo
            return x
        x += step
    return x


@nb.njit(**_JIT)
def ranges_batch(geoms, lims_all, step, limits, refine_tol, out):
    """D ranges (roll, pitch, yaw) of many designs.

    ``geoms`` (M, 7, 3) packs a (rows 0-2), b (3-5), p (6); ``lims_all`` (M, 9);
    ``limits`` (3,) caps each axis; ``out`` (M, 3, 2) receives the lower and upper
    limits (lower <= 0 <= upper), NaN-free: (0, 0) where home is infeasible.
    """
    seg = np.empty((3, 4, 3))
    for m in range(geoms.shape[0]):
        a = geoms[m, 0:3]
        b = geoms[m, 3:6]
        p = geoms[m, 6]
        lims = lims_all[m]
        for axis in range(3):
            up = axis_limit(axis, 1.0, step, limits[axis], refine_tol, a, b, p, lims, seg)
            if up < 0.0:
                out[m, axis, 0] = 0.0
                out[m, axis, 1] = 0.0
                continue
            lo = axis_limit(axis, -1.0, step, limits[axis], refine_tol, a, b, p, lims, seg)
            out[m, axis, 0] = -lo
            out[m, axis, 1] = up
