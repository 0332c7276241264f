"""Reachability of a line of sight with any roll, and the nearest feasible orientation (internal).

The barrel is the platform ``u`` axis, ``R e_x = (cos yaw cos pitch, sin yaw cos pitch, -sin pitch)``
with ``R = Rz(yaw) Ry(pitch) Rx(roll)``: it does not depend on roll.  The rotations pointing the
barrel along a unit vector ``u`` are therefore exactly ``R_los Rx(phi)``, ``R_los = Rz(yaw) Ry(pitch)``
with ``pitch = atan2(-u_z, |u_xy|)``, ``yaw = atan2(u_y, u_x)`` (0 on the vertical), ``phi`` free:
the Euler angles ``(phi, pitch, yaw)``.

Along that circle each squared leg length is a sinusoid of the roll,
``d_i^2 = K_i + A_i cos phi + B_i sin phi`` (``b_i`` lies in the platform plane), so the stroke
condition is cheap to evaluate and its boundary is known in closed form.  :func:`reach_dir` walks
the roll circle outwards from a preferred roll at a fixed step, runs the full §5 check
(:func:`parawrist._core.feasibility.pose_check`, the kernel of ``pw.feasible``) only where the
analytic stroke test passes, and stops at the first feasible roll.  If none is found it also tries
the midpoint of every arc between consecutive exact stroke boundaries, so an arc of stroke-feasible
rolls narrower than the step is not missed.  A roll is reported feasible only after ``pose_check``
accepts it.
"""

from __future__ import annotations

import math

import numpy as np

from .feasibility import new_pose_work, pose_check
from .jit import njit, njit_inline
from .layout import D_MAX, D_MIN, geometry
from .so3 import euler_to_matrix

#: Overlap (m) of the tubes at the best sampled roll below which a collision-limited arc
#: narrower than the roll step may lie next to it: a roll step of 1 deg moves the tubes by at most
#: ~2 mm relative to each other on the hand-sized designs; 3 mm covers it.
REFINE_GAP = 3e-3
#: Subdivisions of the roll step in that finer scan (1/16 deg at the default step).
REFINE_DIV = 16
#: Bisection steps of the boundary distance along one ray (a 1 deg bracket to ~2.4e-4 deg).
BISECT_STEPS = 12
#: Golden-section steps of the azimuth refinement of the nearest point: the bracket (+-1 ring spacing)
#: shrinks to 0.003 of itself; the distance errs to second order in the azimuth, ~1e-6 deg.
GOLDEN_STEPS = 14


@njit_inline
def _frame(u0, u1, u2, F):
    """``R_los`` into ``F`` (3, 3); returns ``(pitch, yaw)`` of the unit vector ``u``."""
    h = math.hypot(u0, u1)
    pitch = math.atan2(-u2, h)
    yaw = math.atan2(u1, u0) if h > 0.0 else 0.0
    euler_to_matrix(0.0, pitch, yaw, F)
    return pitch, yaw


@njit_inline
def _stroke_ok_cs(c, s, C, lo2, hi2):
    """The stroke at the roll of cosine ``c`` and sine ``s`` from the sinusoid coefficients ``C``."""
    for i in range(3):
        d2 = C[i, 0] + C[i, 1] * c + C[i, 2] * s
        if d2 < lo2 or d2 > hi2:
            return False
    return True


@njit_inline
def _stroke_ok(phi, C, lo2, hi2):
    return _stroke_ok_cs(math.cos(phi), math.sin(phi), C, lo2, hi2)


@njit
def reach_dir(u0, u1, u2, r0, nroll, geom, lims, W, F, C, E, out):
    """Is some roll feasible for the unit barrel direction ``u``?  ``out`` (3,) gets the Euler angles.

    The roll nearest ``r0`` on the grid ``r0 + j 2 pi / nroll`` that is feasible (else an exact
    stroke-arc midpoint, else ``r0`` itself with ``False`` returned).  ``W`` pose work, ``F``
    (3, 3), ``C`` (3, 3), ``E`` (12,) scratch.
    """
    pitch, yaw = _frame(u0, u1, u2, F)
    a, b, p = geometry(geom)
    dmin, dmax = lims[D_MIN], lims[D_MAX]
    lo2, hi2 = dmin * dmin, dmax * dmax
    for i in range(3):
        w0, w1, w2 = p[0] - a[i, 0], p[1] - a[i, 1], p[2] - a[i, 2]
        c0 = F[0, 0] * w0 + F[1, 0] * w1 + F[2, 0] * w2
        c1 = F[0, 1] * w0 + F[1, 1] * w1 + F[2, 1] * w2
        c2 = F[0, 2] * w0 + F[1, 2] * w1 + F[2, 2] * w2
        bx, by = b[i, 0], b[i, 1]
        C[i, 0] = w0 * w0 + w1 * w1 + w2 * w2 + bx * bx + by * by + 2.0 * c0 * bx
        C[i, 1] = 2.0 * by * c1
        C[i, 2] = 2.0 * by * c2
    # the exact stroke boundaries (each d_i^2 = K + M cos(phi - theta) crosses a limit at most twice)
    two_pi = 2.0 * math.pi
    ne = 0
    for i in range(3):
        m = math.hypot(C[i, 1], C[i, 2])
        if m <= 0.0:
            continue
        th = math.atan2(C[i, 2], C[i, 1])
        for lim in (lo2, hi2):
            x = (lim - C[i, 0]) / m
            if -1.0 < x < 1.0:
                ac = math.acos(x)
                E[ne] = (th + ac) % two_pi
                E[ne + 1] = (th - ac) % two_pi
                ne += 2
    for i in range(1, ne):  # insertion sort (at most 12)
        x = E[i]
        j = i - 1
        while j >= 0 and E[j] > x:
            E[j + 1] = E[j]
            j -= 1
        E[j + 1] = x
    # no arc of stroke-feasible rolls at all: unreachable without a single full check
    any_arc = _stroke_ok(r0, C, lo2, hi2) if ne == 0 else False
    for i in range(ne):
        nxt = E[i + 1] if i + 1 < ne else E[0] + two_pi
        if _stroke_ok(0.5 * (E[i] + nxt), C, lo2, hi2):
            any_arc = True
            break
    if not any_arc:
        out[0], out[1], out[2] = r0, pitch, yaw
        return False
    step = two_pi / nroll
    cd, sd = math.cos(step), math.sin(step)
    cp, sp = math.cos(r0), math.sin(r0)  # cos, sin of r0 + j step (rotated step by step)
    cm, sm = cp, sp  # ... of r0 - j step
    best_gap = -1e300
    best_phi = r0
    for k in range(nroll):
        j = (k + 1) // 2
        if k % 2 == 1:
            cp, sp = cp * cd - sp * sd, sp * cd + cp * sd
            phi, c, sn = r0 + step * j, cp, sp
        elif k > 0:
            cm, sm = cm * cd + sm * sd, sm * cd - cm * sd
            phi, c, sn = r0 - step * j, cm, sm
        else:
            phi, c, sn = r0, cp, sp
        if _stroke_ok_cs(c, sn, C, lo2, hi2):
            s_ok, a_ok, gap = pose_check(phi, pitch, yaw, geom, lims, W)
            if s_ok and a_ok and gap > 0.0:
                out[0], out[1], out[2] = phi, pitch, yaw
                return True
            if s_ok and a_ok and gap > best_gap:
                best_gap = gap
                best_phi = phi
    # a collision-limited arc narrower than the step: a finer scan around the smallest overlap
    if best_gap > -REFINE_GAP:
        for k in range(1, 2 * REFINE_DIV):
            phi = best_phi - step + step * k / REFINE_DIV
            if _stroke_ok(phi, C, lo2, hi2):
                s_ok, a_ok, gap = pose_check(phi, pitch, yaw, geom, lims, W)
                if s_ok and a_ok and gap > 0.0:
                    out[0], out[1], out[2] = phi, pitch, yaw
                    return True
    # a stroke-limited arc narrower than the step: the midpoint of each arc between two boundaries
    for i in range(ne):
        nxt = E[i + 1] if i + 1 < ne else E[0] + two_pi
        mid = 0.5 * (E[i] + nxt)
        mid += two_pi * math.floor((r0 - mid) / two_pi + 0.5)
        if _stroke_ok(mid, C, lo2, hi2):
            s_ok, a_ok, gap = pose_check(mid, pitch, yaw, geom, lims, W)
            if s_ok and a_ok and gap > 0.0:
                out[0], out[1], out[2] = mid, pitch, yaw
                return True
    out[0], out[1], out[2] = r0, pitch, yaw
    return False


@njit_inline
def _ray(u, e1, e2, rho, alpha, d):
    """The unit direction at angle ``rho`` from ``u``, azimuth ``alpha`` in the basis ``(e1, e2)``."""
    cr, sr = math.cos(rho), math.sin(rho)
    ca, sa = math.cos(alpha), math.sin(alpha)
    for m in range(3):
        d[m] = cr * u[m] + sr * (ca * e1[m] + sa * e2[m])
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    d[0] /= n
    d[1] /= n
    d[2] /= n


@njit
def _boundary(u, e1, e2, alpha, lo, hi, r0, nroll, geom, lims, W, F, C, E, d, qo):
    """Smallest reachable ``rho`` along azimuth ``alpha`` by bisection in ``[lo, hi]`` (``hi`` tried first).

    Returns ``(rho, found)``; ``qo`` gets the feasible orientation at ``rho`` when found.
    """
    _ray(u, e1, e2, hi, alpha, d)
    if not reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo):
        return hi, False
    q0, q1, q2 = qo[0], qo[1], qo[2]
    for _ in range(BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        _ray(u, e1, e2, mid, alpha, d)
        if reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo):
            hi = mid
            q0, q1, q2 = qo[0], qo[1], qo[2]
        else:
            lo = mid
    qo[0], qo[1], qo[2] = q0, q1, q2
    return hi, True


@njit
def nearest_dir(u, r0, nroll, drho, geom, lims, W, F, C, E, out):
    """The feasible orientation whose barrel is nearest the unit vector ``u``; returns the angle, rad.

    Rings of directions at ``rho = k drho`` around ``u`` (azimuth spacing about ``drho`` on the
    sphere) are scanned outwards until one holds a reachable direction; along each reachable
    azimuth of that ring the boundary is bisected between the two rings, and a golden-section
    search over the azimuth around the best one refines the minimum.  ``out`` gets the Euler
    angles (``u`` itself at ``r0`` and ``pi`` returned if no ring holds a reachable direction).
    """
    if reach_dir(u[0], u[1], u[2], r0, nroll, geom, lims, W, F, C, E, out):
        return 0.0
    e1 = np.empty(3)
    e2 = np.empty(3)
    d = np.empty(3)
    qo = np.empty(3)
    qb = np.empty(3)
    # a basis of the plane normal to u
    if abs(u[0]) <= abs(u[1]) and abs(u[0]) <= abs(u[2]):
        e1[0], e1[1], e1[2] = 0.0, -u[2], u[1]
    elif abs(u[1]) <= abs(u[2]):
        e1[0], e1[1], e1[2] = u[2], 0.0, -u[0]
    else:
        e1[0], e1[1], e1[2] = -u[1], u[0], 0.0
    n = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    e1 /= n
    e2[0] = u[1] * e1[2] - u[2] * e1[1]
    e2[1] = u[2] * e1[0] - u[0] * e1[2]
    e2[2] = u[0] * e1[1] - u[1] * e1[0]
    kmax = int(math.ceil(math.pi / drho))
    best = math.pi
    qb[0], qb[1], qb[2] = out[0], out[1], out[2]
    found = False
    best_alpha = 0.0
    width = 0.0
    for k in range(1, kmax + 1):
        rho = min(k * drho, math.pi)
        rlo = (k - 1) * drho
        na = max(6, int(math.ceil(2.0 * math.pi * math.sin(rho) / drho)))
        off = 0.5 if k % 2 == 0 else 0.0
        for m in range(na):
            alpha = 2.0 * math.pi * (m + off) / na
            _ray(u, e1, e2, rho, alpha, d)
            if reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo):
                rb, ok = _boundary(u, e1, e2, alpha, rlo, rho, r0, nroll, geom, lims, W, F, C, E, d, qo)
                if ok and rb < best:
                    best = rb
                    best_alpha = alpha
                    qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
                    found = True
                    width = 2.0 * math.pi / na
        if found:
            break
    if not found:
        out[0], out[1], out[2] = qb[0], qb[1], qb[2]
        return math.pi
    # golden section over the azimuth of the boundary distance around the best azimuth
    rlo = max(0.0, best - drho)
    rhi = min(math.pi, best + drho)
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    x0, x3 = best_alpha - width, best_alpha + width
    x1 = x3 - g * (x3 - x0)
    x2 = x0 + g * (x3 - x0)
    f1, ok1 = _boundary(u, e1, e2, x1, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo)
    if ok1 and f1 < best:
        best = f1
        qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    f2, ok2 = _boundary(u, e1, e2, x2, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo)
    if ok2 and f2 < best:
        best = f2
        qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    for _ in range(GOLDEN_STEPS):
        if f1 < f2:
            x3, x2, f2 = x2, x1, f1
            x1 = x3 - g * (x3 - x0)
            f1, ok1 = _boundary(u, e1, e2, x1, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo)
            if ok1 and f1 < best:
                best = f1
                qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
        else:
            x0, x1, f1 = x1, x2, f2
            x2 = x0 + g * (x3 - x0)
            f2, ok2 = _boundary(u, e1, e2, x2, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo)
            if ok2 and f2 < best:
                best = f2
                qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    out[0], out[1], out[2] = qb[0], qb[1], qb[2]
    # the exact angle between u and the barrel of the returned orientation
    euler_to_matrix(qb[0], qb[1], qb[2], F)
    cx = u[1] * F[2, 0] - u[2] * F[1, 0]
    cy = u[2] * F[0, 0] - u[0] * F[2, 0]
    cz = u[0] * F[1, 0] - u[1] * F[0, 0]
    dot = u[0] * F[0, 0] + u[1] * F[1, 0] + u[2] * F[2, 0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)


@njit
def reach_batch(u, r0, nroll, drho, nearest, geom, lims, ok, q, err):
    """:func:`reach_dir` (and :func:`nearest_dir` for the unreachable ones if ``nearest``) per row.

    ``u`` (N, 3) unit vectors, ``r0`` (N,) preferred rolls; ``ok`` (N,) bool, ``q`` (N, 3),
    ``err`` (N,) rad (0 where reachable; ``pi`` where not and ``nearest`` is False).
    """
    W = new_pose_work()
    F = np.empty((3, 3))
    C = np.empty((3, 3))
    E = np.empty(12)
    out = np.empty(3)
    for k in range(u.shape[0]):
        r = reach_dir(u[k, 0], u[k, 1], u[k, 2], r0[k], nroll, geom, lims, W, F, C, E, out)
        ok[k] = r
        if r:
            err[k] = 0.0
        elif nearest:
            err[k] = nearest_dir(u[k], r0[k], nroll, drho, geom, lims, W, F, C, E, out)
        else:
            err[k] = math.pi
        q[k, 0], q[k, 1], q[k, 2] = out[0], out[1], out[2]
