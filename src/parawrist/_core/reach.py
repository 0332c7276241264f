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

Along a sequence of lines of sight (a target tracked at the control rate), :func:`aim_track` gives the
safe aim per sample: :func:`safe_roll` where the direction is reachable, the nearest feasible
orientation continued from the previous sample (:func:`nearest_warm`) where it is not.
:func:`shape_safe` is the sentry reference's rate- and acceleration-limited tracker with every step
kept in the safe set.
"""

from __future__ import annotations

import math

import numpy as np

from .feasibility import new_pose_work, pose_check
from .jit import njit, njit_inline
from .layout import D_MAX, D_MIN, geometry
from .loop import jq_and_legs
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
def reach_dir(u0, u1, u2, r0, nroll, geom, lims, W, F, C, E, out, kmax=-1):
    """Is some roll feasible for the unit barrel direction ``u``?  ``out`` (3,) gets the Euler angles.

    The roll nearest ``r0`` on the grid ``r0 + j 2 pi / nroll`` that is feasible (else an exact
    stroke-arc midpoint, else ``r0`` itself with ``False`` returned).  ``W`` pose work, ``F``
    (3, 3), ``C`` (3, 3), ``E`` (12,) scratch.
    """
    pitch, yaw = _frame(u0, u1, u2, F)
    return reach_angles(pitch, yaw, r0, nroll, geom, lims, W, F, C, E, out, kmax)


@njit
def reach_angles(pitch, yaw, r0, nroll, geom, lims, W, F, C, E, out, kmax=-1):
    """:func:`reach_dir` for the barrel direction of ``(pitch, yaw)`` given as angles.

    ``F`` must hold ``R_los = Rz(yaw) Ry(pitch)`` (:func:`_frame` fills it); :func:`reach_pitch_yaw`
    fills it itself.  ``kmax > 0`` scans only the ``kmax`` grid rolls nearest ``r0`` (a roll window of
    ``+-(kmax // 2)`` steps; the arc midpoints outside it are skipped too); default every roll.
    """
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
    nk = nroll if kmax <= 0 else min(kmax, nroll)
    half = math.pi + 1.0 if kmax <= 0 else (kmax // 2) * step + 1e-12
    for k in range(nk):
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
        if abs(mid - r0) <= half and _stroke_ok(mid, C, lo2, hi2):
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
def _boundary(u, e1, e2, alpha, lo, hi, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax=-1):
    """Smallest reachable ``rho`` along azimuth ``alpha`` by bisection in ``[lo, hi]`` (``hi`` tried first).

    Returns ``(rho, found)``; ``qo`` gets the feasible orientation at ``rho`` when found.
    """
    _ray(u, e1, e2, hi, alpha, d)
    if not reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo, kmax):
        return hi, False
    q0, q1, q2 = qo[0], qo[1], qo[2]
    for _ in range(BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        _ray(u, e1, e2, mid, alpha, d)
        if reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo, kmax):
            hi = mid
            q0, q1, q2 = qo[0], qo[1], qo[2]
        else:
            lo = mid
    qo[0], qo[1], qo[2] = q0, q1, q2
    return hi, True


@njit
def nearest_dir(u, r0, nroll, drho, geom, lims, W, F, C, E, out, kmax=-1):
    """The feasible orientation whose barrel is nearest the unit vector ``u``; returns the angle, rad.

    Rings of directions at ``rho = k drho`` around ``u`` (azimuth spacing about ``drho`` on the
    sphere) are scanned outwards until one holds a reachable direction; along each reachable
    azimuth of that ring the boundary is bisected between the two rings, and a golden-section
    search over the azimuth around the best one refines the minimum.  ``out`` gets the Euler
    angles (``u`` itself at ``r0`` and ``pi`` returned if no ring holds a reachable direction).
    ``kmax > 0`` searches only the rolls within ``+-(kmax // 2)`` grid steps of ``r0`` (:func:`reach_angles`).
    """
    if reach_dir(u[0], u[1], u[2], r0, nroll, geom, lims, W, F, C, E, out, kmax):
        return 0.0
    e1 = np.empty(3)
    e2 = np.empty(3)
    d = np.empty(3)
    qo = np.empty(3)
    qb = np.empty(3)
    _basis(u, e1, e2)  # of the plane normal to u
    kring = int(math.ceil(math.pi / drho))
    best = math.pi
    qb[0], qb[1], qb[2] = out[0], out[1], out[2]
    found = False
    best_alpha = 0.0
    width = 0.0
    for k in range(1, kring + 1):
        rho = min(k * drho, math.pi)
        rlo = (k - 1) * drho
        na = max(6, int(math.ceil(2.0 * math.pi * math.sin(rho) / drho)))
        off = 0.5 if k % 2 == 0 else 0.0
        for m in range(na):
            alpha = 2.0 * math.pi * (m + off) / na
            _ray(u, e1, e2, rho, alpha, d)
            if reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo, kmax):
                rb, ok = _boundary(u, e1, e2, alpha, rlo, rho, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax)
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
    f1, ok1 = _boundary(u, e1, e2, x1, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax)
    if ok1 and f1 < best:
        best = f1
        qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    f2, ok2 = _boundary(u, e1, e2, x2, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax)
    if ok2 and f2 < best:
        best = f2
        qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    for _ in range(GOLDEN_STEPS):
        if f1 < f2:
            x3, x2, f2 = x2, x1, f1
            x1 = x3 - g * (x3 - x0)
            f1, ok1 = _boundary(u, e1, e2, x1, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax)
            if ok1 and f1 < best:
                best = f1
                qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
        else:
            x0, x1, f1 = x1, x2, f2
            x2 = x0 + g * (x3 - x0)
            f2, ok2 = _boundary(u, e1, e2, x2, rlo, rhi, r0, nroll, geom, lims, W, F, C, E, d, qo, kmax)
            if ok2 and f2 < best:
                best = f2
                qb[0], qb[1], qb[2] = qo[0], qo[1], qo[2]
    out[0], out[1], out[2] = qb[0], qb[1], qb[2]
    return barrel_angle(u, qb[0], qb[1], qb[2], F)  # the exact angle to the returned orientation's barrel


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


# --- tracking along a sequence of lines of sight (the sentry's aim) -----------------------------
#: Bisection steps of the roll edge between an infeasible preferred roll and a feasible one found
#: by the scan (a 1 deg bracket to ~1e-6 deg; the step a reference takes per period is ~1e-3 rad).
ROLL_EDGE_STEPS = 20
#: Width to which the warm boundary search bisects the distance along one azimuth, rad (1e-5 deg;
#: the noise of the azimuth refinement, and so the jitter of the boundary point along the boundary,
#: scales with it: at the cold search's 4e-6 rad the point jumped by ~1e-4 rad at each refinement).
TRACK_TOL = 2e-7
#: A roll found at the edge of its feasible arc is moved this far into the arc when that is still
#: feasible, rad (0.5 deg): the shaped reference, lagging the target by up to ~1e-3 rad, then stays
#: inside the arc instead of being repaired at every step.
ROLL_INSET = 0.008726646259971648
#: Leg-length inset (m) of the shaped reference's projection onto a stroke limit of the safe set.
PROJECT_INSET = 1e-7
#: Passes of that projection (one violated leg at a time; two converge to ~1e-12 m on these scales).
PROJECT_PASSES = 3
#: Smallest half-width of the warm bracket around the previous boundary distance, rad.
TRACK_MIN_BRACKET = 2e-5
#: Largest half-width of the warm bracket, rad (0.06 deg; the bracket still widens when it must).
TRACK_MAX_BRACKET = 1e-3
#: The refinement's side points are searched at most this far (rad, 0.06 deg) beyond the best distance
#: plus ``h^2`` (their distance exceeds the minimum by ~rho h^2 / 2 <= h^2 / 2).
TRACK_WIDEN_SLACK = 1e-3
#: Half-width of the azimuth window of the warm search's golden-section refinement, rad: the nearest
#: point moves by far less than ``rho h`` between refinements; a kink of the boundary (a corner of
#: the reach, where the nearest point may sit or leave) is handled, unlike by a parabola.
TRACK_AZIMUTH_STEP = 0.05
#: The warm search refines (at once, with a window twice this wide at least) when the line of sight has
#: turned by this much of the distance to the boundary since the last refinement (sum of
#: ``|u_k - u_k-1| / rho``, rad): the nearest point's azimuth turns about that fast where the boundary
#: curves, fast when the target is just out of reach.
TRACK_DRIFT = 0.05
#: Golden-section steps of that refinement: the window shrinks to 0.008 of itself (8e-4 rad of azimuth;
#: the distance errs to second order in it, ~rho 3e-7 rad).
TRACK_GOLDEN_STEPS = 10
#: The cold search replaces the warm one when it is better by more than this, rad (a farther part
#: of the boundary became the nearest: the aim jumps there).
TRACK_SWITCH_TOL = 1e-4
#: A replaced boundary point this far (rad, barrel angle) from the warm one is a jump of the aim.
TRACK_JUMP_ANGLE = 0.01
#: Half-width of the roll window of the second cold search (rad, 90 deg), when the nearest point over
#: every roll lies where the aim cannot go (e.g. behind the mount: the platform rolled by ~180 deg,
#: looking up, a part of the feasible set not connected to home): the nearest point with the roll
#: within 90 deg of the aim's.
ROLL_WINDOW = 0.5 * math.pi
#: Bisection steps of the shaped reference's repair along the segment to the (feasible) target.
REPAIR_STEPS = 30
#: A repaired step may move the pose at most this many rate-limited steps (``rmax dt``) from where the
#: tracker put it; a farther repair (the segment to the target crosses the unreachable set) holds the
#: previous, feasible pose instead (the reference must never jump).
REPAIR_MAX_STEPS = 4.0
#: Spacing (rad, 0.25 deg, the largest Euler step) at which the straight path to a farther nearest
#: point is checked before the aim switches to it: the shaping slews along that path.
PATH_STEP = 0.004363323129985824


@njit
def reach_pitch_yaw(pitch, yaw, r0, nroll, geom, lims, W, F, C, E, out):
    """:func:`reach_angles` with ``F`` filled here (the barrel direction of ``(pitch, yaw)``)."""
    euler_to_matrix(0.0, pitch, yaw, F)
    return reach_angles(pitch, yaw, r0, nroll, geom, lims, W, F, C, E, out)


@njit_inline
def pose_ok(roll, pitch, yaw, geom, lims, W):
    """The safe set at one pose: :func:`pose_check` with every condition holding."""
    s_ok, a_ok, gap = pose_check(roll, pitch, yaw, geom, lims, W)
    return s_ok and a_ok and gap > 0.0


@njit
def safe_roll(pitch, yaw, r_pref, nroll, geom, lims, W, F, C, E, out):
    """A feasible roll for the barrel direction ``(pitch, yaw)``, as near ``r_pref`` as found.

    ``r_pref`` itself when feasible; else the scan's feasible roll nearest it, moved by bisection
    to the edge of its arc that faces ``r_pref`` (so the roll follows an arc's edge continuously as
    the arc moves), and ``ROLL_INSET`` into the arc when that is feasible.  Returns False (``out`` = ``(r_pref, pitch, yaw)``) when no roll is feasible.
    """
    if pose_ok(r_pref, pitch, yaw, geom, lims, W):
        out[0], out[1], out[2] = r_pref, pitch, yaw
        return True
    if not reach_pitch_yaw(pitch, yaw, r_pref, nroll, geom, lims, W, F, C, E, out):
        return False
    bad, good = r_pref, out[0]
    for _ in range(ROLL_EDGE_STEPS):
        mid = 0.5 * (bad + good)
        if pose_ok(mid, pitch, yaw, geom, lims, W):
            good = mid
        else:
            bad = mid
    inset = good + (ROLL_INSET if good > r_pref else -ROLL_INSET)
    out[0] = inset if pose_ok(inset, pitch, yaw, geom, lims, W) else good
    return True


@njit_inline
def _basis(u, e1, e2):
    """An orthonormal basis ``(e1, e2)`` of the plane normal to the unit vector ``u``."""
    if abs(u[0]) <= abs(u[1]) and abs(u[0]) <= abs(u[2]):
        e1[0], e1[1], e1[2] = 0.0, -u[2], u[1]
    elif abs(u[1]) <= abs(u[2]):
        e1[0], e1[1], e1[2] = u[2], 0.0, -u[0]
    else:
        e1[0], e1[1], e1[2] = -u[1], u[0], 0.0
    n = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    e1[0] /= n
    e1[1] /= n
    e1[2] /= n
    e2[0] = u[1] * e1[2] - u[2] * e1[1]
    e2[1] = u[2] * e1[0] - u[0] * e1[2]
    e2[2] = u[0] * e1[1] - u[1] * e1[0]


@njit_inline
def barrel_angle(u, q0, q1, q2, F):
    """Angle (rad) between the unit vector ``u`` and the barrel of ``(q0, q1, q2)``; ``F`` scratch."""
    euler_to_matrix(q0, q1, q2, F)
    cx = u[1] * F[2, 0] - u[2] * F[1, 0]
    cy = u[2] * F[0, 0] - u[0] * F[2, 0]
    cz = u[0] * F[1, 0] - u[1] * F[0, 0]
    dot = u[0] * F[0, 0] + u[1] * F[1, 0] + u[2] * F[2, 0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)


@njit
def _bracketed(u, e1, e2, alpha, rho, delta, top, r0, nroll, geom, lims, W, F, C, E, d, qo, hi0=-1.0):
    """The boundary distance along azimuth ``alpha``, searched in ``rho +- delta`` (widened as needed,
    outwards up to ``top``: a ray that misses the reach before it is not followed to a far part of it).
    ``hi0 >= 0`` starts the outer end there instead (a distance known to be reachable).

    Returns ``(rho_b, found)``; ``qo`` gets the feasible orientation at ``rho_b``.
    """
    top = min(top, math.pi)
    hi = min(rho + delta, top) if hi0 < 0.0 else hi0
    lo = max(min(rho - delta, hi - delta), 0.0)
    step = delta
    _ray(u, e1, e2, hi, alpha, d)
    while not reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo):
        if hi >= top:
            return math.pi, False
        lo = hi
        step *= 2.0
        hi = min(hi + step, top)
        _ray(u, e1, e2, hi, alpha, d)
    q0, q1, q2 = qo[0], qo[1], qo[2]
    step = delta
    while lo > 0.0:
        _ray(u, e1, e2, lo, alpha, d)
        if not reach_dir(d[0], d[1], d[2], r0, nroll, geom, lims, W, F, C, E, qo):
            break
        hi = lo
        q0, q1, q2 = qo[0], qo[1], qo[2]
        step *= 2.0
        lo = max(lo - step, 0.0)
    while hi - lo > TRACK_TOL:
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
def nearest_warm(u, qprev, w, delta, refine, h, nroll, geom, lims, W, F, C, E, S, out):
    """The nearest feasible orientation for ``u``, continued from the previous sample's ``qprev`` (3,).

    Two predictions of the azimuth (about ``u``) of the new boundary point: that of the previous
    point itself (right where the nearest point sits at a corner of the reach) and the previous
    direction ``w`` (3,) from the line of sight to its point, transported to the plane normal to ``u``
    (right on a smooth part of the boundary, whose normal barely turns: the point moves with the line
    of sight).  Along each the boundary distance is bracketed (``+- delta``) and bisected, the better
    is kept; with ``refine`` a golden-section search over the azimuth (``+-h`` rad) refines it.  The roll is kept as near ``qprev[0]`` as feasible
    (:func:`safe_roll`).  ``S`` (4, 3) scratch.  Returns the pointing error of ``out`` (rad), or ``pi``
    if nothing was found (the caller then searches cold).
    """
    e1, e2, d, qo = S[0], S[1], S[2], S[3]
    _basis(u, e1, e2)
    r0 = qprev[0]
    # the previous point's own azimuth: the point itself is reachable there
    euler_to_matrix(qprev[0], qprev[1], qprev[2], F)
    bu = F[0, 0] * u[0] + F[1, 0] * u[1] + F[2, 0] * u[2]
    v1 = (F[0, 0] - bu * u[0]) * e1[0] + (F[1, 0] - bu * u[1]) * e1[1] + (F[2, 0] - bu * u[2]) * e1[2]
    v2 = (F[0, 0] - bu * u[0]) * e2[0] + (F[1, 0] - bu * u[1]) * e2[1] + (F[2, 0] - bu * u[2]) * e2[2]
    alpha = math.atan2(v2, v1)
    rho_c = math.atan2(math.hypot(v1, v2), bu)
    best, ok0 = _bracketed(u, e1, e2, alpha, rho_c, delta, rho_c + delta, r0, nroll, geom, lims, W, F, C, E, d, qo,
                           rho_c)
    if not ok0:
        return math.pi
    out[0], out[1], out[2] = qo[0], qo[1], qo[2]
    # the transported direction, accepted only where it does better
    wu = w[0] * u[0] + w[1] * u[1] + w[2] * u[2]
    v1 = (w[0] - wu * u[0]) * e1[0] + (w[1] - wu * u[1]) * e1[1] + (w[2] - wu * u[2]) * e1[2]
    v2 = (w[0] - wu * u[0]) * e2[0] + (w[1] - wu * u[1]) * e2[1] + (w[2] - wu * u[2]) * e2[2]
    if v1 * v1 + v2 * v2 > 0.25:
        alpha_t = math.atan2(v2, v1)
        ft, okt = _bracketed(u, e1, e2, alpha_t, best, delta, best, r0, nroll, geom, lims, W, F, C, E, d, qo)
        if okt and ft < best:
            best = ft
            alpha = alpha_t
            out[0], out[1], out[2] = qo[0], qo[1], qo[2]
    if refine:  # golden section over the azimuth in +-h (a kink of the boundary, e.g. at a corner, is fine)
        side = best + h * h + TRACK_WIDEN_SLACK
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        x0, x3 = alpha - h, alpha + h
        x1 = x3 - g * (x3 - x0)
        x2 = x0 + g * (x3 - x0)
        f0 = best
        f1, ok1 = _bracketed(u, e1, e2, x1, f0, delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
        if not ok1:
            f1 = side
        elif f1 < best:
            best = f1
            out[0], out[1], out[2] = qo[0], qo[1], qo[2]
        f2, ok2 = _bracketed(u, e1, e2, x2, f0, delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
        if not ok2:
            f2 = side
        elif f2 < best:
            best = f2
            out[0], out[1], out[2] = qo[0], qo[1], qo[2]
        for _ in range(TRACK_GOLDEN_STEPS):
            if f1 < f2:
                x3, x2, f2 = x2, x1, f1
                x1 = x3 - g * (x3 - x0)
                f1, ok1 = _bracketed(u, e1, e2, x1, min(f1, f2), delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
                if not ok1:
                    f1 = side
                elif f1 < best:
                    best = f1
                    out[0], out[1], out[2] = qo[0], qo[1], qo[2]
            else:
                x0, x1, f1 = x1, x2, f2
                x2 = x0 + g * (x3 - x0)
                f2, ok2 = _bracketed(u, e1, e2, x2, min(f1, f2), delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
                if not ok2:
                    f2 = side
                elif f2 < best:
                    best = f2
                    out[0], out[1], out[2] = qo[0], qo[1], qo[2]
    if safe_roll(out[1], out[2], r0, nroll, geom, lims, W, F, C, E, qo):
        out[0] = qo[0]
    return barrel_angle(u, out[0], out[1], out[2], F)


@njit
def _segment_ok(qa, qb, geom, lims, W):
    """Every pose of the straight Euler-angle path from ``qa`` to ``qb`` is in the safe set, checked
    every ``PATH_STEP`` at most."""
    d0, d1, dy = qb[0] - qa[0], qb[1] - qa[1], qb[2] - qa[2]
    span = max(abs(d0), abs(d1), abs(dy))
    n = int(math.ceil(span / PATH_STEP))
    for j in range(1, n + 1):
        s = j / n
        if not pose_ok(qa[0] + s * d0, qa[1] + s * d1, qa[2] + s * dy, geom, lims, W):
            return False
    return True


@njit
def _path_to(qa, qb, geom, lims, W):
    """Can the aim move from ``qa`` to ``qb`` (3,) along a feasible straight Euler path?  ``qb`` is
    rewritten to the representation of that path: its roll nearest ``qa``'s, its yaw the short or
    the long way round (through the front: the way into a reach that does not span yaw = pi),
    whichever path is feasible (:func:`_segment_ok`)."""
    dm = qb[0] - qa[0]
    qb[0] = qa[0] + dm - 2.0 * math.pi * math.floor(dm / (2.0 * math.pi) + 0.5)
    dm = qb[2] - qa[2]
    short = dm - 2.0 * math.pi * math.floor(dm / (2.0 * math.pi) + 0.5)
    qb[2] = qa[2] + short
    if _segment_ok(qa, qb, geom, lims, W):
        return True
    qb[2] = qa[2] + (short - 2.0 * math.pi if short > 0.0 else short + 2.0 * math.pi)
    if _segment_ok(qa, qb, geom, lims, W):
        return True
    qb[2] = qa[2] + short
    return False


@njit_inline
def _toward(u, q0, q1, q2, F, w):
    """``w`` = the unit direction, normal to ``u``, towards the barrel of ``(q0, q1, q2)``; False if none."""
    euler_to_matrix(q0, q1, q2, F)
    bu = F[0, 0] * u[0] + F[1, 0] * u[1] + F[2, 0] * u[2]
    w[0] = F[0, 0] - bu * u[0]
    w[1] = F[1, 0] - bu * u[1]
    w[2] = F[2, 0] - bu * u[2]
    n = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if n <= 1e-300:
        return False
    w[0] /= n
    w[1] /= n
    w[2] /= n
    return True


@njit
def aim_track(u, pitch, yaw, r_pref, roll_step, nroll, drho, refine_every, global_every, geom, lims, ok, q, err, jump):
    """The safe aim along a sequence of lines of sight (one per control sample).

    Per sample ``k``: if the barrel direction ``(pitch[k], yaw[k])`` (that of the unit vector
    ``u[k]``) is reachable, ``q[k]`` points exactly along it with the feasible roll nearest
    ``r_pref[k]`` (:func:`safe_roll`; with ``roll_step > 0`` the preference is first brought within
    ``roll_step`` rad of the previous sample's roll, so the roll returns to the schedule gradually,
    e.g. after the target comes back into reach), ``ok[k]`` True, ``err[k]`` 0.  Otherwise ``q[k]`` is the
    nearest feasible orientation and ``err[k]`` its pointing error: found cold
    (:func:`nearest_dir`) at the first sample out of reach, then continued warm from the previous
    sample (:func:`nearest_warm`), refined every ``refine_every`` samples (sooner, and over a wider
    azimuth, when the line of sight turns fast against its distance to the boundary: ``TRACK_DRIFT``)
    and compared with a cold
    search every ``global_every`` samples: where that one is better by ``TRACK_SWITCH_TOL`` and the
    straight path to it from the current aim is feasible (:func:`_segment_ok`), the aim switches to it
    (``jump[k]`` True if it is farther than ``TRACK_JUMP_ANGLE``: the aim jumps; its roll is then taken
    the short way round from the current aim, its yaw the short or the long way, whichever path is
    feasible).  A nearer point that cannot be reached along
    such a path is not taken; the nearest point with the roll within ``ROLL_WINDOW`` of the aim's is
    then tried instead, and failing that the aim stays on its part of the boundary (a local minimum of
    the error).  ``u`` (N, 3); ``pitch``, ``yaw``, ``r_pref`` (N,) rad.
    """
    W = new_pose_work()
    F = np.empty((3, 3))
    C = np.empty((3, 3))
    E = np.empty(12)
    out = np.empty(3)
    qw = np.empty(3)
    qprev = np.empty(3)
    wdir = np.empty(3)
    S = np.empty((4, 3))
    kwin = 2 * int(math.ceil(ROLL_WINDOW * nroll / (2.0 * math.pi))) + 1
    warm = False
    k_ref = 0
    k_glob = 0
    last = 0.0
    dlast = 0.0
    drift = 0.0
    for k in range(u.shape[0]):
        jump[k] = False
        rp = r_pref[k]
        if roll_step > 0.0 and k > 0:  # towards the preference at a bounded rate (e.g. after a return)
            if rp > q[k - 1, 0] + roll_step:
                rp = q[k - 1, 0] + roll_step
            elif rp < q[k - 1, 0] - roll_step:
                rp = q[k - 1, 0] - roll_step
        if safe_roll(pitch[k], yaw[k], rp, nroll, geom, lims, W, F, C, E, out):
            ok[k] = True
            err[k] = 0.0
            q[k, 0], q[k, 1], q[k, 2] = out[0], out[1], out[2]
            warm = False
            continue
        ok[k] = False
        r0 = q[k - 1, 0] if k > 0 else r_pref[k]
        e = math.pi
        if warm:
            qprev[0], qprev[1], qprev[2] = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
            delta = min(max(4.0 * dlast, TRACK_MIN_BRACKET), TRACK_MAX_BRACKET)
            is_glob = k - k_glob >= global_every
            du = math.sqrt((u[k, 0] - u[k - 1, 0]) ** 2 + (u[k, 1] - u[k - 1, 1]) ** 2 + (u[k, 2] - u[k - 1, 2]) ** 2)
            drift += du / max(last, 1e-9)
            refine = is_glob or k - k_ref >= refine_every or drift > TRACK_DRIFT
            h = min(max(TRACK_AZIMUTH_STEP, 2.0 * drift), 1.0)
            e = nearest_warm(u[k], qprev, wdir, delta, refine, h, nroll, geom, lims, W, F, C, E, S, qw)
            if refine:
                k_ref = k
                drift = 0.0
            if is_glob or e >= math.pi:
                k_glob = k
                accept = False
                for kw in (-1, kwin):  # every roll; then, if that is out of the aim's way, a roll window
                    if accept:
                        break
                    ec = nearest_dir(u[k], r0, nroll, drho, geom, lims, W, F, C, E, out, kw)
                    if ec < e - TRACK_SWITCH_TOL:
                        if safe_roll(out[1], out[2], r0, nroll, geom, lims, W, F, C, E, qprev):
                            out[0] = qprev[0]
                        qprev[0], qprev[1], qprev[2] = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
                        accept = _path_to(qprev, out, geom, lims, W)
                if accept:
                    jump[k] = True
                    if e < math.pi:
                        euler_to_matrix(out[0], out[1], out[2], F)
                        b0, b1, b2 = F[0, 0], F[1, 0], F[2, 0]
                        euler_to_matrix(qw[0], qw[1], qw[2], F)
                        cb = b0 * F[0, 0] + b1 * F[1, 0] + b2 * F[2, 0]
                        jump[k] = math.acos(min(1.0, max(-1.0, cb))) > TRACK_JUMP_ANGLE
                    e = ec
                    qw[0], qw[1], qw[2] = out[0], out[1], out[2]
        else:  # the first sample out of reach (an exit: normally next to the last aim)
            e = nearest_dir(u[k], r0, nroll, drho, geom, lims, W, F, C, E, qw)
            if e < math.pi and safe_roll(qw[1], qw[2], r0, nroll, geom, lims, W, F, C, E, out):
                qw[0] = out[0]
            if e < math.pi and k > 0:
                qprev[0], qprev[1], qprev[2] = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
                ok_path = _path_to(qprev, qw, geom, lims, W)
                if not ok_path:  # the nearest point of a roll window, if that one is on the aim's way
                    e = nearest_dir(u[k], r0, nroll, drho, geom, lims, W, F, C, E, qw, kwin)
                    if e < math.pi and safe_roll(qw[1], qw[2], r0, nroll, geom, lims, W, F, C, E, out):
                        qw[0] = out[0]
                    ok_path = e < math.pi and _path_to(qprev, qw, geom, lims, W)
                if ok_path:
                    euler_to_matrix(qw[0], qw[1], qw[2], F)
                    b0, b1, b2 = F[0, 0], F[1, 0], F[2, 0]
                    euler_to_matrix(qprev[0], qprev[1], qprev[2], F)
                    cb = b0 * F[0, 0] + b1 * F[1, 0] + b2 * F[2, 0]
                    jump[k] = math.acos(min(1.0, max(-1.0, cb))) > TRACK_JUMP_ANGLE
                else:
                    e = math.pi
            k_ref = k
            k_glob = k
            drift = 0.0
            last = e
        if e < math.pi and not _toward(u[k], qw[0], qw[1], qw[2], F, wdir):
            e = math.pi
        if e >= math.pi:  # nothing feasible found near: hold the previous aim (or the preference)
            if k > 0:
                qw[0], qw[1], qw[2] = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
            else:
                qw[0], qw[1], qw[2] = r_pref[k], pitch[k], yaw[k]
            e = barrel_angle(u[k], qw[0], qw[1], qw[2], F)
            warm = k > 0 and _toward(u[k], qw[0], qw[1], qw[2], F, wdir)  # continue from the held aim
        else:
            warm = True
        dlast = abs(e - last)
        last = e
        err[k] = e
        q[k, 0], q[k, 1], q[k, 2] = qw[0], qw[1], qw[2]


@njit
def _project_stroke(qk, geo, cw, Jq, dl, dd, zero, lims):
    """Move ``qk`` (3,) in place onto the safe set's stroke limits (``PROJECT_INSET`` inside) where a leg
    is beyond one: the least-norm Euler-angle step per violated leg (``d_i + grad d_i . dq = limit``),
    ``PROJECT_PASSES`` passes (``zero`` (3,) zeros: the rates of the Jacobian call).  Returns True if
    every leg ends within the limits."""
    lo, hi = lims[D_MIN] + PROJECT_INSET, lims[D_MAX] - PROJECT_INSET
    for _ in range(PROJECT_PASSES):
        jq_and_legs(geo, qk, zero, cw, Jq, dl, dd)
        done = True
        for i in range(3):
            g = 0.0
            if dl[i] > hi:
                g = dl[i] - hi
            elif dl[i] < lo:
                g = dl[i] - lo
            if g != 0.0:
                done = False
                nn = Jq[i, 0] ** 2 + Jq[i, 1] ** 2 + Jq[i, 2] ** 2
                if nn <= 1e-300:
                    return False
                for m in range(3):
                    qk[m] -= g * Jq[i, m] / nn
        if done:
            return True
    jq_and_legs(geo, qk, zero, cw, Jq, dl, dd)
    return bool(lo - PROJECT_INSET <= dl[0] <= hi + PROJECT_INSET and lo - PROJECT_INSET <= dl[1] <= hi + PROJECT_INSET
                and lo - PROJECT_INSET <= dl[2] <= hi + PROJECT_INSET)


@njit
def shape_safe(q_target, tgt_rate, q0, dt, rmax, amax, gain, geo, cw, leg_max, safe, geom, lims, nroll,
               q, qd, qdd, repaired):
    """The rate- and acceleration-limited tracker of ``sentry.reference.shape_reference``, kept safe.

    The step of the second-order tracker (see there) toward ``q_target`` (N, 3) with the target
    rates ``tgt_rate`` (N, 3); ``leg_max`` > 0 scales the rate so no leg of the reference moves
    faster (m/s).  With ``safe``, a step whose pose leaves the safe set (``lims``) is repaired: a leg
    beyond a stroke limit is projected back onto it (:func:`_project_stroke`, the pose slides along
    the boundary); if that does not give a safe pose, the pose keeps its barrel direction with the
    nearest feasible roll (:func:`safe_roll`) or moves along the segment to its (feasible) target to
    the first feasible point, whichever is nearer, unless that moves it more than ``REPAIR_MAX_STEPS``
    rate-limited steps: then the previous pose is held.  The rate becomes the step taken (capped at ``rmax``).  ``repaired`` (N,) flags those samples.
    """
    n = q_target.shape[0]
    W = new_pose_work()
    F = np.empty((3, 3))
    C = np.empty((3, 3))
    E = np.empty(12)
    out = np.empty(3)
    Jq = np.empty((3, 3))
    dl = np.empty(3)
    dd = np.empty(3)
    vdes = np.empty(3)
    v = np.zeros(3)
    zero = np.zeros(3)
    for m in range(3):
        q[0, m] = q0[m]
        qd[0, m] = 0.0
        qdd[0, m] = 0.0
    repaired[0] = False
    for k in range(1, n):
        for m in range(3):
            err = q_target[k, m] - q[k - 1, m]
            ae = abs(err)
            sg = 1.0 if err > 0.0 else (-1.0 if err < 0.0 else 0.0)
            vt = tgt_rate[k, m]
            x = vt + sg * min(gain * ae, math.sqrt(2.0 * amax[m] * ae))
            vdes[m] = min(max(x, -rmax[m]), rmax[m])
        if leg_max > 0.0:
            jq_and_legs(geo, q[k - 1], vdes, cw, Jq, dl, dd)
            top = max(abs(dd[0]), abs(dd[1]), abs(dd[2]))
            if top > leg_max:
                s = leg_max / top
                for m in range(3):
                    vdes[m] = vdes[m] * s
        for m in range(3):
            a = min(max((vdes[m] - v[m]) / dt, -amax[m]), amax[m])
            v[m] = v[m] + a * dt
            q[k, m] = q[k - 1, m] + v[m] * dt
            qd[k, m] = v[m]
            qdd[k, m] = a
        repaired[k] = False
        if not safe or pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):
            continue
        repaired[k] = True
        if _project_stroke(q[k], geo, cw, Jq, dl, dd, zero, lims) and pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):
            for m in range(3):
                vm = min(max((q[k, m] - q[k - 1, m]) / dt, -rmax[m]), rmax[m])
                qdd[k, m] = min(max((vm - qd[k - 1, m]) / dt, -amax[m]), amax[m])
                qd[k, m] = vm
                v[m] = vm
            continue
        for m in range(3):
            q[k, m] = q[k - 1, m] + v[m] * dt
        c0, c1, c2 = q[k, 0], q[k, 1], q[k, 2]
        t0, t1, t2 = q_target[k, 0], q_target[k, 1], q_target[k, 2]
        # along the segment to the target (feasible by construction): the first feasible point
        lo, hi = 0.0, 1.0
        for _ in range(REPAIR_STEPS):
            mid = 0.5 * (lo + hi)
            if pose_ok(c0 + mid * (t0 - c0), c1 + mid * (t1 - c1), c2 + mid * (t2 - c2), geom, lims, W):
                hi = mid
            else:
                lo = mid
        s0, s1, s2 = c0 + hi * (t0 - c0), c1 + hi * (t1 - c1), c2 + hi * (t2 - c2)
        if not pose_ok(s0, s1, s2, geom, lims, W):  # rounding at hi = 1: the target itself
            s0, s1, s2 = t0, t1, t2
        dseg = (s0 - c0) ** 2 + (s1 - c1) ** 2 + (s2 - c2) ** 2
        # or the same barrel direction at the nearest feasible roll
        if safe_roll(c1, c2, c0, nroll, geom, lims, W, F, C, E, out):
            if (out[0] - c0) ** 2 < dseg:
                s0 = out[0]
                s1, s2 = c1, c2
        far = ((s0 - c0) / rmax[0]) ** 2 + ((s1 - c1) / rmax[1]) ** 2 + ((s2 - c2) / rmax[2]) ** 2
        if far > (REPAIR_MAX_STEPS * dt) ** 2:  # hold the previous pose
            s0, s1, s2 = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
        q[k, 0], q[k, 1], q[k, 2] = s0, s1, s2
        for m in range(3):
            vm = min(max((q[k, m] - q[k - 1, m]) / dt, -rmax[m]), rmax[m])
            qdd[k, m] = min(max((vm - qd[k - 1, m]) / dt, -amax[m]), amax[m])
            qd[k, m] = vm
            v[m] = vm
