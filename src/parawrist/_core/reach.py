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

import heapq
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
#: How far (rad, 5 deg) from the previous sample's roll the aim looks for the arc of feasible rolls it
#: is on, at the next line of sight: between two control samples the edges of an arc move by ~1e-3 rad
#: (faster only as the arc shrinks to nothing); an arc not found within this window has vanished.
ROLL_CONNECT = 0.08726646259971647
#: Step (rad, 0.25 deg) of that local search, outwards from the previous roll on both sides.
ROLL_CONNECT_STEP = 0.004363323129985824
#: Step (rad, 0.25 deg, as ``ROLL_CONNECT_STEP``) at which :func:`arc_roll` looks for the edges of the arc of
#: feasible rolls at a boundary point before bisecting them: an arc's hole narrower than this is not seen
#: (the clipped roll is checked, and the feasible seed kept if it falls in one).
ROLL_ARC_STEP = 0.004363323129985824
#: The warm boundary search's point is taken this far (rad, 0.0057 deg) into the reach along its azimuth from
#: the line of sight: on the boundary itself the arc of feasible rolls shrinks to one roll (the point is the
#: tip of a thin ridge of the safe set), so the reference's 50 ms moving average of the points
#: (``sentry.reference._smooth_boundary``) left the safe set and was pulled back to the raw points, whose
#: steps along the boundary (~1e-4 rad: the azimuth refinement's resolution) the controllers turned into
#: force reversals.  1e-4 rad is ~6 % of the conventions' 0.1 deg boundary gap.
BOUNDARY_INSET = 1e-4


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
def _edge_inside(pitch, yaw, good, bad, geom, lims, W):
    """The edge of the arc of feasible rolls between the feasible roll ``good`` and the infeasible
    ``bad`` over the direction ``(pitch, yaw)`` (``ROLL_EDGE_STEPS`` bisections), moved ``ROLL_INSET``
    into the arc (away from ``bad``) when that is feasible (rad)."""
    for _ in range(ROLL_EDGE_STEPS):
        mid = 0.5 * (bad + good)
        if pose_ok(mid, pitch, yaw, geom, lims, W):
            good = mid
        else:
            bad = mid
    inset = good + (ROLL_INSET if good > bad else -ROLL_INSET)
    return inset if pose_ok(inset, pitch, yaw, geom, lims, W) else good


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
    out[0] = _edge_inside(pitch, yaw, out[0], r_pref, geom, lims, W)
    return True


@njit
def _arc_edge(pitch, yaw, good, sgn, reach, geom, lims, W):
    """The edge on the side ``sgn`` (+-1) of the arc of feasible rolls over ``(pitch, yaw)`` that holds the
    feasible roll ``good``: stepped outwards by ``ROLL_ARC_STEP`` up to ``reach`` rad beyond ``good``, then
    bisected (``ROLL_EDGE_STEPS``).  Returns ``(edge, found)``: the feasible side of the bracket, rad;
    ``found`` False when the arc reaches beyond ``reach`` (``edge`` is then meaningless)."""
    r = good
    while True:
        nxt = r + sgn * ROLL_ARC_STEP
        if sgn * (nxt - good) > reach:
            return r, False
        if not pose_ok(nxt, pitch, yaw, geom, lims, W):
            bad = nxt
            for _ in range(ROLL_EDGE_STEPS):
                mid = 0.5 * (r + bad)
                if pose_ok(mid, pitch, yaw, geom, lims, W):
                    r = mid
                else:
                    bad = mid
            return r, True
        r = nxt


@njit
def arc_roll(pitch, yaw, seed, r_pref, geom, lims, W):
    """The roll (rad) of the boundary point over the barrel direction ``(pitch, yaw)``, a continuous
    function of the edges ``lo < hi`` of its arc of feasible rolls (the one holding the feasible roll
    ``seed``, or ``r_pref`` when that is feasible) and of the preference ``r_pref``:
    ``clip(r_pref, lo + m, hi - m)``, ``m = min(ROLL_INSET, (hi - lo) / 2)``.

    In a wide arc that is ``r_pref``, or ``ROLL_INSET`` inside the edge it lies beyond; in an arc
    narrower than ``2 ROLL_INSET`` (at the reach boundary the arc shrinks to the one roll at which the
    direction is reachable) its midpoint, which moves continuously with the direction.  (:func:`safe_roll`
    kept ``r_pref`` while it was feasible, then stepped ``ROLL_INSET`` in from the edge: along the
    boundary the roll moved in steps of ~0.5 deg, which the controllers' feed-forward turned into force
    reversals.)  The edges are searched only as far as they matter (``2 ROLL_INSET`` beyond ``seed`` and
    ``r_pref``); ``seed`` is returned if the clipped roll is not feasible (a hole in the arc finer than
    ``ROLL_ARC_STEP``)."""
    if pose_ok(r_pref, pitch, yaw, geom, lims, W):
        if pose_ok(r_pref + ROLL_INSET, pitch, yaw, geom, lims, W) and pose_ok(r_pref - ROLL_INSET, pitch, yaw,
                                                                              geom, lims, W):
            return r_pref
        seed = r_pref
    hi, f_hi = _arc_edge(pitch, yaw, seed, 1.0, max(r_pref - seed, 0.0) + 2.0 * ROLL_INSET, geom, lims, W)
    lo, f_lo = _arc_edge(pitch, yaw, seed, -1.0, max(seed - r_pref, 0.0) + 2.0 * ROLL_INSET, geom, lims, W)
    if not f_hi:
        hi = 1e300
    if not f_lo:
        lo = -1e300
    m = min(ROLL_INSET, 0.5 * (hi - lo))
    r = min(max(r_pref, lo + m), hi - m)
    return r if pose_ok(r, pitch, yaw, geom, lims, W) else seed


@njit
def connected_roll(pitch, yaw, r_prev, rp, geom, lims, W, out):
    """The feasible roll for the barrel direction ``(pitch, yaw)`` on the arc of feasible rolls that
    continues the previous sample's roll ``r_prev``, as near ``rp`` (within ``ROLL_CONNECT_STEP`` of
    ``r_prev``) as that arc allows; ``out[0]`` gets it (rad).

    ``rp`` itself when feasible; else the arc's edge facing ``rp`` (bisection; ``ROLL_INSET`` into the
    arc when that is feasible), the arc found at ``r_prev`` or, if the arc has moved off it, by a scan
    outwards from ``r_prev`` (``ROLL_CONNECT_STEP`` steps up to ``ROLL_CONNECT``).  Returns False when
    no feasible roll lies within ``ROLL_CONNECT`` of ``r_prev``: the aim's arc has vanished, and any
    other arc is reached only by leaving the line of sight (the fibre of feasible rolls over one
    direction is a union of disjoint arcs).
    """
    sgn = 1.0 if rp > r_prev else (-1.0 if rp < r_prev else 0.0)
    if pose_ok(rp, pitch, yaw, geom, lims, W):
        if sgn == 0.0 or pose_ok(rp + sgn * ROLL_INSET, pitch, yaw, geom, lims, W):
            out[0] = rp
            return True
        # the edge is less than ROLL_INSET ahead: stay that far from it (the aim moves with the edge,
        # continuously; a step back into the arc each time the edge is met would be a saw-tooth)
        out[0] = _edge_inside(pitch, yaw, rp, rp + sgn * ROLL_INSET, geom, lims, W)
        return True
    if pose_ok(r_prev, pitch, yaw, geom, lims, W):
        good, bad = r_prev, rp
    else:
        n = int(math.ceil(ROLL_CONNECT / ROLL_CONNECT_STEP))
        found = False
        good, bad = r_prev, r_prev
        for j in range(1, n + 1):
            for sgn in (1.0, -1.0):
                r = r_prev + sgn * j * ROLL_CONNECT_STEP
                if pose_ok(r, pitch, yaw, geom, lims, W):
                    good, bad = r, r - sgn * ROLL_CONNECT_STEP
                    found = True
                    break
            if found:
                break
        if not found:
            return False
    out[0] = _edge_inside(pitch, yaw, good, bad, geom, lims, W)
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
    is kept; with ``refine`` a golden-section search over the azimuth (``+-h`` rad) refines it.  The roll is kept as near ``qprev[0]`` as its arc of
    feasible rolls allows, continuously (:func:`arc_roll`: the arc's midpoint where it is narrow).  ``S`` (4, 3) scratch.  Returns the pointing error of ``out`` (rad), or ``pi``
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
    ba = alpha  # the azimuth of the best boundary point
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
            ba = x1
            out[0], out[1], out[2] = qo[0], qo[1], qo[2]
        f2, ok2 = _bracketed(u, e1, e2, x2, f0, delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
        if not ok2:
            f2 = side
        elif f2 < best:
            best = f2
            ba = x2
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
                    ba = x1
                    out[0], out[1], out[2] = qo[0], qo[1], qo[2]
            else:
                x0, x1, f1 = x1, x2, f2
                x2 = x0 + g * (x3 - x0)
                f2, ok2 = _bracketed(u, e1, e2, x2, min(f1, f2), delta, side, r0, nroll, geom, lims, W, F, C, E, d, qo)
                if not ok2:
                    f2 = side
                elif f2 < best:
                    best = f2
                    ba = x2
                    out[0], out[1], out[2] = qo[0], qo[1], qo[2]
    # BOUNDARY_INSET into the reach along that azimuth, where the arc of feasible rolls has a width
    _ray(u, e1, e2, best + BOUNDARY_INSET, ba, d)
    pitch, yaw = _frame(d[0], d[1], d[2], F)
    if pose_ok(out[0], pitch, yaw, geom, lims, W):
        out[1], out[2] = pitch, yaw
    elif reach_dir(d[0], d[1], d[2], out[0], nroll, geom, lims, W, F, C, E, qo):
        out[0], out[1], out[2] = qo[0], qo[1], qo[2]
    out[0] = arc_roll(out[1], out[2], out[0], r0, geom, lims, W)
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
    ``r_pref[k]`` (:func:`safe_roll`), ``ok[k]`` True, ``err[k]`` 0.  With ``roll_step > 0`` (tracking)
    the preference is first brought within ``roll_step`` rad of the previous sample's roll, so the roll
    returns to the schedule gradually (e.g. after the target comes back into reach), and the roll stays
    on the arc of feasible rolls the previous sample's was on (:func:`connected_roll`: over one
    direction the feasible rolls form disjoint arcs, joined only through other directions); when that
    arc has vanished the aim takes :func:`safe_roll`'s on another arc and ``jump[k]`` is True (the
    reference must go round to it: ``shape_safe`` plans the way).  Otherwise ``q[k]`` is the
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
        if roll_step > 0.0 and k > 0 and connected_roll(pitch[k], yaw[k], q[k - 1, 0], rp, geom, lims, W, out):
            ok[k] = True  # on the arc of rolls the aim is on (the previous sample's, moved with the target)
            err[k] = 0.0
            q[k, 0], q[k, 1], q[k, 2] = out[0], pitch[k], yaw[k]
            warm = False
            continue
        if safe_roll(pitch[k], yaw[k], rp, nroll, geom, lims, W, F, C, E, out):
            ok[k] = True
            err[k] = 0.0
            # tracking (roll_step > 0), an arc that is not the previous sample's is a jump: its arc has
            # vanished (or the aim comes from a boundary point of another part of the reach)
            jump[k] = roll_step > 0.0 and k > 0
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


# --- a feasible path for the shaped reference when the straight way is blocked ------------------
# The safe set of one design is a thin, curved region of the Euler-angle space; between two of its
# poses a straight path is often blocked (e.g. two arcs of feasible rolls over one direction, joined
# only far away).  When the shaping cannot move toward its target it plans a path over a grid of cells
# (A*, 26 neighbours, roll and yaw periodic), evaluated lazily (a cell's pose is checked the first time
# the search reaches it), and shortcuts it into straight segments checked every PATH_STEP.
# Hand-written: SciPy's graph searches need the whole graph built first (2.9 million cells, ~1 s of
# feasibility checks per design), where the search here visits only what it needs, in compiled code.
#: Cell of the planning grid, rad (2 deg).
PLAN_CELL = 0.03490658503988659
#: Cells in roll and yaw (the full turn) and in pitch (from -88 deg to 88 deg: away from gimbal lock).
PLAN_NR = 180
PLAN_NP = 89
PLAN_PITCH0 = -1.53588974175501
#: The shaping plans when its repair has held the previous pose this many samples in a row, with its
#: target farther than ``PLAN_FAR`` (rad, largest Euler angle difference): the straight way is blocked.
PLAN_AFTER = 100
PLAN_FAR = 0.02
#: Searches of one plan: each drops a cell entered through the unsafe set and searches again.
PLAN_REPAIRS = 20
#: Longest path searched, rad (a full turn: the detours between the parts of a reach measured on the
#: paper's designs are 6-7 rad long).
PLAN_MAX_LEN = 2.5 * math.pi
#: Samples ahead over which the planner looks for the target it can intercept.
PLAN_HORIZON = 10000
#: Path speed assumed for that interception, as a fraction of the smallest rate limit (the follower
#: stops at each waypoint).
PLAN_SPEED = 0.5
#: Samples before a failed plan is tried again.
PLAN_RETRY = 250
#: The shortcut looks this many cells ahead along the path for the farthest one a straight segment reaches.
PLAN_SHORTCUT = 96
#: Most waypoints of a planned path.
PLAN_MAX_WAYPOINTS = 512
#: Gain (1/s) of the path follower's approach to each waypoint (it stops at each one, on the checked
#: straight segments), and the distance (rad) at which a waypoint counts as reached.
PLAN_GAIN = 200.0
PLAN_ARRIVE = 1e-4
#: Every this many samples along a path the follower checks whether the straight way to the (moving)
#: target has become feasible, and leaves the path if so.
PLAN_CHECK = 20


@njit_inline
def _wrap(x):
    """``x`` (rad) wrapped into ``[-pi, pi)``."""
    return x - 2.0 * math.pi * math.floor((x + math.pi) / (2.0 * math.pi))


@njit
def _cell_ok(grid, ir, ip, iy, geom, lims, W):
    """Is the pose of a planning cell in the safe set?  ``grid`` caches it (0 unknown, 1 yes, 2 no)."""
    v = grid[ir, ip, iy]
    if v == 0:
        good = pose_ok(-math.pi + ir * PLAN_CELL, PLAN_PITCH0 + ip * PLAN_CELL, -math.pi + iy * PLAN_CELL,
                       geom, lims, W)
        grid[ir, ip, iy] = 1 if good else 2
        return good
    return v == 1


@njit
def _cell_angles(c, near, out):
    """The angles of cell ``c`` into ``out`` (3,), roll and yaw the turn nearest ``near`` (3,)."""
    ir = c // (PLAN_NP * PLAN_NR)
    ip = (c // PLAN_NR) % PLAN_NP
    iy = c % PLAN_NR
    r = -math.pi + ir * PLAN_CELL
    y = -math.pi + iy * PLAN_CELL
    out[0] = near[0] + _wrap(r - near[0])
    out[1] = PLAN_PITCH0 + ip * PLAN_CELL
    out[2] = near[2] + _wrap(y - near[2])


@njit_inline
def _cell_indices(q):
    """The (roll, pitch, yaw) indices of the planning cell nearest the pose ``q`` (3,) rad (roll and yaw
    not yet wrapped into the grid, pitch not clipped: the callers look at the cells around it)."""
    return (int(round((_wrap(q[0]) + math.pi) / PLAN_CELL)), int(round((q[1] - PLAN_PITCH0) / PLAN_CELL)),
            int(round((_wrap(q[2]) + math.pi) / PLAN_CELL)))


@njit
def _end_cell(q, grid, geom, lims, W, tmp):
    """The nearest feasible cell within two cells of ``q`` (3,) joined to it by a feasible straight
    segment, or -1."""
    ir0, ip0, iy0 = _cell_indices(q)
    best, bd = -1, 1e300
    for dr in range(-2, 3):
        for dp in range(-2, 3):
            for dy in range(-2, 3):
                ip = ip0 + dp
                if ip < 0 or ip >= PLAN_NP:
                    continue
                ir = (ir0 + dr) % PLAN_NR
                iy = (iy0 + dy) % PLAN_NR
                c = (ir * PLAN_NP + ip) * PLAN_NR + iy
                _cell_angles(c, q, tmp)
                dd = (tmp[0] - q[0]) ** 2 + (tmp[1] - q[1]) ** 2 + (tmp[2] - q[2]) ** 2
                if dd < bd and _cell_ok(grid, ir, ip, iy, geom, lims, W) and _segment_ok(q, tmp, geom, lims, W):
                    best, bd = c, dd
    return best


@njit
def plan_search(qa, grid, geom, lims, W, g, parent, tmp):
    """Shortest paths over the planning grid from the pose ``qa`` (3,) rad, in the safe set: Dijkstra
    over the feasible cells (26 neighbours, roll and yaw periodic, Euclidean steps in rad), up to a
    length of ``PLAN_MAX_LEN``.  ``g`` (cells,) gets each cell's path length (inf: not reached),
    ``parent`` (cells,) its predecessor (-1 at the start cell, which is joined to ``qa`` by a feasible
    straight segment).  Returns the start cell, or -1 if no cell near ``qa`` is joined to it.
    """
    ca = _end_cell(qa, grid, geom, lims, W, tmp)
    if ca < 0:
        return -1
    g[:] = np.inf
    parent[:] = -1
    g[ca] = 0.0
    heap = [(0.0, ca)]
    while len(heap) > 0:
        gc, c = heapq.heappop(heap)
        if gc > g[c] or gc > PLAN_MAX_LEN:
            continue
        ir = c // (PLAN_NP * PLAN_NR)
        ip = (c // PLAN_NR) % PLAN_NP
        iy = c % PLAN_NR
        for dr in range(-1, 2):
            for dp in range(-1, 2):
                for dy in range(-1, 2):
                    if dr == 0 and dp == 0 and dy == 0:
                        continue
                    jp = ip + dp
                    if jp < 0 or jp >= PLAN_NP:
                        continue
                    jr = (ir + dr) % PLAN_NR
                    jy = (iy + dy) % PLAN_NR
                    n = (jr * PLAN_NP + jp) * PLAN_NR + jy
                    gn = gc + PLAN_CELL * math.sqrt(dr * dr + dp * dp + dy * dy)
                    if gn < g[n] and _cell_ok(grid, jr, jp, jy, geom, lims, W):
                        g[n] = gn
                        parent[n] = c
                        heapq.heappush(heap, (gn, n))
    return ca


@njit
def plan_extract(qa, qb, cb, parent, geom, lims, W, way):
    """The path found by :func:`plan_search` from ``qa`` to the cell ``cb`` and on to the pose ``qb``
    (3,) rad, as waypoints ``way[0] = qa, ..., way[n - 1]`` (n, 3) joined by straight segments checked
    every ``PATH_STEP`` (the grid path shortcut: from each waypoint the farthest cell, up to
    ``PLAN_SHORTCUT`` ahead, that a feasible segment reaches); the last is ``qb`` with its roll and yaw
    shifted by whole turns to the representation the path arrives in.  Returns ``n``; ``-(c + 2)`` when
    the grid path crosses the unsafe set on its way into the cell ``c`` (a passage finer than a cell);
    0 when the path fails otherwise (its end, or too many waypoints).
    """
    tmp = np.empty(3)
    m = 0
    c = cb
    while c >= 0:
        m += 1
        c = parent[c]
    pts = np.empty((m + 2, 3))
    pts_cell = np.full(m + 2, -1, dtype=np.int64)
    c = cb
    for i in range(m, 0, -1):
        pts_cell[i] = c
        c = parent[c]
    pts[0, 0], pts[0, 1], pts[0, 2] = qa[0], qa[1], qa[2]
    for i in range(1, m + 1):
        _cell_angles(pts_cell[i], pts[i - 1], tmp)
        pts[i, 0], pts[i, 1], pts[i, 2] = tmp[0], tmp[1], tmp[2]
    pts[m + 1, 0] = pts[m, 0] + _wrap(qb[0] - pts[m, 0])
    pts[m + 1, 1] = qb[1]
    pts[m + 1, 2] = pts[m, 2] + _wrap(qb[2] - pts[m, 2])
    npts = m + 2
    if not _segment_ok(pts[m], pts[m + 1], geom, lims, W):
        return 0
    way[0, 0], way[0, 1], way[0, 2] = qa[0], qa[1], qa[2]
    nw = 1
    i = 0
    while i < npts - 1:
        j = min(i + PLAN_SHORTCUT, npts - 1)  # the farthest first: visibility along the path is not monotone
        while j > i + 1 and not _segment_ok(pts[i], pts[j], geom, lims, W):
            j -= 1
        if j == i + 1 and not _segment_ok(pts[i], pts[j], geom, lims, W):
            # two neighbouring cells joined through the unsafe set (a passage finer than a cell)
            return -(int(pts_cell[j]) + 2) if j <= m else 0
        if nw >= way.shape[0]:
            return 0
        way[nw, 0], way[nw, 1], way[nw, 2] = pts[j, 0], pts[j, 1], pts[j, 2]
        nw += 1
        i = j
    return nw


@njit
def _near_goal(q, g):
    """The reached cell (least path length in ``g``) among the 27 around the pose ``q`` (3,):
    ``(cell, length)``; ``(-1, inf)`` if none was reached."""
    ir0, ip0, iy0 = _cell_indices(q)
    best, bg = -1, np.inf
    for dr in range(-1, 2):
        for dp in range(-1, 2):
            for dy in range(-1, 2):
                ip = ip0 + dp
                if ip < 0 or ip >= PLAN_NP:
                    continue
                c = (((ir0 + dr) % PLAN_NR) * PLAN_NP + ip) * PLAN_NR + (iy0 + dy) % PLAN_NR
                if g[c] < bg:
                    best, bg = c, g[c]
    return best, bg


@njit
def plan_intercept(k, q_target, off, q_from, grid, geom, lims, W, g, parent, way, rate):
    """A feasible path from the pose ``q_from`` to the target sequence ``q_target`` (N, 3) (+ ``off``, whole
    turns) from sample ``k`` on: the first sample ``j >= k`` whose target the path reaches by then at the
    path speed ``rate`` (rad/s per control sample: rad) (the target keeps moving while the reference
    goes round; a path to where it is now would be chased); failing that within ``PLAN_HORIZON``
    samples, the sample of the nearest reachable target.  Returns ``(n_waypoints, j)`` (``n = 0``: none).
    """
    tmp = np.empty(3)
    qb = np.empty(3)
    for _ in range(PLAN_REPAIRS):
        if plan_search(q_from, grid, geom, lims, W, g, parent, tmp) < 0:
            return 0, k
        nw, j = _intercept(k, q_target, off, q_from, geom, lims, W, g, parent, way, rate, qb)
        if nw >= 0:
            return nw, j
        c = -nw - 2  # a cell entered through the unsafe set: dropped from the grid (lazily, like a PRM)
        grid[c // (PLAN_NP * PLAN_NR), (c // PLAN_NR) % PLAN_NP, c % PLAN_NR] = 2
    return 0, k


@njit
def _intercept(k, q_target, off, q_from, geom, lims, W, g, parent, way, rate, qb):
    """The goal choice and path of :func:`plan_intercept` over one search (``g``, ``parent``)."""
    n = q_target.shape[0]
    best_j, best_c, best_g = -1, -1, np.inf
    for j in range(k, min(n, k + PLAN_HORIZON)):
        for m in range(3):
            qb[m] = q_target[j, m] + off[m]
        c, gc = _near_goal(qb, g)
        if gc < best_g:
            best_j, best_c, best_g = j, c, gc
        if gc < np.inf and gc + 2.0 * PLAN_CELL <= rate * (j - k):
            best_j, best_c = j, c
            break
    if best_j < 0:
        return 0, k
    for m in range(3):
        qb[m] = q_target[best_j, m] + off[m]
    nw = plan_extract(q_from, qb, best_c, parent, geom, lims, W, way)
    return nw, best_j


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


@njit_inline
def _rate_of_step(q, qd, qdd, v, k, dt, rmax, amax):
    """The shaped reference's rate and acceleration at sample ``k`` after its pose was set other than
    by the tracker (a repair, a hold, a planned path): the step taken, capped at ``rmax`` and
    ``amax``; the tracker's rate ``v`` (3,) follows."""
    for m in range(3):
        vm = min(max((q[k, m] - q[k - 1, m]) / dt, -rmax[m]), rmax[m])
        qdd[k, m] = min(max((vm - qd[k - 1, m]) / dt, -amax[m]), amax[m])
        qd[k, m] = vm
        v[m] = vm


@njit
def shape_safe(q_target, tgt_rate, q0, dt, rmax, amax, gain, geo, cw, leg_max, safe, geom, lims, nroll,
               free_roll, q, qd, qdd):
    """The rate- and acceleration-limited tracker of ``sentry.reference.shape_reference``, kept safe.

    The step of the second-order tracker (see there) toward ``q_target`` (N, 3) with the target
    rates ``tgt_rate`` (N, 3); ``leg_max`` > 0 scales the rate so no leg of the reference moves
    faster (m/s).  With ``safe``, a step whose pose leaves the safe set (``lims``) is repaired: a leg
    beyond a stroke limit is projected back onto it (:func:`_project_stroke`, the pose slides along
    the boundary); if that does not give a safe pose, the pose keeps its barrel direction with the
    nearest feasible roll (:func:`safe_roll`) or moves along the segment to its (feasible) target to
    the first feasible point, whichever is nearer, unless that moves it more than ``REPAIR_MAX_STEPS``
    rate-limited steps: then the previous pose is held.  The rate becomes the step taken (capped at
    ``rmax``).  With ``free_roll[k]`` the target's roll is free: where the straight roll to it over its
    direction is blocked, the reference keeps its own roll (:func:`connected_roll`).

    A reference held for ``PLAN_AFTER`` samples in a row while its target is farther than ``PLAN_FAR``
    is blocked (the straight way to the target leaves the safe set): it plans a feasible path to where
    it can intercept the target (:func:`plan_intercept`) and follows it segment by segment (straight,
    stopping at each waypoint, at the rate, acceleration and leg-speed limits), then tracks the target
    again, in the representation (roll and yaw up to whole turns) the path arrived in.  A failed plan is
    tried again ``PLAN_RETRY`` samples later.  Returns ``(plans, failed)``: the paths followed and the
    plans that found none.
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
    off = np.zeros(3)  # whole turns of roll and yaw added to the target after a planned path
    tk = np.empty(3)
    qs = np.empty(3)
    grid = np.zeros((1, 1, 1), dtype=np.uint8)  # the planning grid and search, allocated at the first plan
    g_len = np.zeros(1)
    parent = np.zeros(1, dtype=np.int64)
    prate = PLAN_SPEED * min(rmax[0], min(rmax[1], rmax[2])) * dt
    way = np.empty((PLAN_MAX_WAYPOINTS, 3))
    useg = np.empty(3)
    n_way = 0  # > 0 while a path is followed: way[wi] is the waypoint ahead
    wi = 0
    s_along = 0.0
    v_along = 0.0
    seg_len = 0.0
    blocked = 0
    next_try = 0
    plans = 0
    failed = 0
    k_plan = 0
    for m in range(3):
        q[0, m] = q0[m]
        qd[0, m] = 0.0
        qdd[0, m] = 0.0
    for k in range(1, n):
        if n_way > 0:  # follow the planned path: straight along the segment way[wi - 1] -> way[wi]
            if s_along == 0.0 and v_along == 0.0:
                seg_len = 0.0
                for m in range(3):
                    useg[m] = way[wi, m] - way[wi - 1, m]
                    seg_len += useg[m] * useg[m]
                seg_len = math.sqrt(seg_len)
                for m in range(3):
                    useg[m] = useg[m] / seg_len if seg_len > 0.0 else 0.0
            vmax = 1e300
            amx = 1e300
            for m in range(3):
                if abs(useg[m]) > 0.0:
                    vmax = min(vmax, rmax[m] / abs(useg[m]))
                    amx = min(amx, amax[m] / abs(useg[m]))
            if leg_max > 0.0:
                jq_and_legs(geo, q[k - 1], useg, cw, Jq, dl, dd)
                top = max(abs(dd[0]), abs(dd[1]), abs(dd[2]))
                if top * vmax > leg_max:
                    vmax = leg_max / top
            rem = seg_len - s_along
            vd = min(PLAN_GAIN * rem, math.sqrt(2.0 * amx * max(rem, 0.0)), vmax)
            a = min(max((vd - v_along) / dt, -amx), amx)
            v_along += a * dt
            s_along = min(s_along + v_along * dt, seg_len)
            for m in range(3):
                q[k, m] = way[wi - 1, m] + s_along * useg[m]
            if not pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):  # off the checked points: give up
                n_way = 0
                next_try = k + PLAN_RETRY
                for m in range(3):
                    q[k, m] = q[k - 1, m]
                v_along = 0.0
            elif seg_len - s_along <= PLAN_ARRIVE:
                wi += 1
                s_along = 0.0
                v_along = 0.0
                if wi >= n_way:
                    n_way = 0
            elif (k - k_plan) % PLAN_CHECK == 0:  # the target may have become reachable the straight way
                for m in range(3):
                    tk[m] = q_target[k, m] + off[m]
                for m in (0, 2):
                    tk[m] = q[k, m] + _wrap(tk[m] - q[k, m])
                if _segment_ok(q[k], tk, geom, lims, W):
                    for m in (0, 2):
                        off[m] = 2.0 * math.pi * round((tk[m] - q_target[k, m]) / (2.0 * math.pi))
                    n_way = 0
            _rate_of_step(q, qd, qdd, v, k, dt, rmax, amax)
            if n_way == 0 and wi > 0:
                wi = 0
                blocked = 0
            continue
        for m in range(3):
            tk[m] = q_target[k, m] + off[m]
        if safe and free_roll[k] and abs(tk[0] - q[k - 1, 0]) > PATH_STEP:
            # the target points along its line of sight at any roll: if the reference cannot roll to the
            # target's over that direction (another arc of feasible rolls), it keeps its own arc
            qs[0], qs[1], qs[2] = q[k - 1, 0], tk[1], tk[2]
            if not _segment_ok(qs, tk, geom, lims, W):
                # (it stays at its roll, moved only where the arc's edge pushes it: toward the target's
                # roll it would ride the edge, a leg at its stroke margin, for nothing)
                if connected_roll(tk[1], tk[2], q[k - 1, 0], q[k - 1, 0], geom, lims, W, out):
                    tk[0] = out[0]
        for m in range(3):
            err = tk[m] - q[k - 1, m]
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
        if not safe or pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):
            blocked = 0
            continue
        held = False
        if _project_stroke(q[k], geo, cw, Jq, dl, dd, zero, lims) and pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):
            _rate_of_step(q, qd, qdd, v, k, dt, rmax, amax)
        else:
            for m in range(3):
                q[k, m] = q[k - 1, m] + v[m] * dt
            c0, c1, c2 = q[k, 0], q[k, 1], q[k, 2]
            t0, t1, t2 = tk[0], tk[1], tk[2]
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
            held = far > (REPAIR_MAX_STEPS * dt) ** 2
            if held:  # hold the previous pose
                s0, s1, s2 = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2]
            q[k, 0], q[k, 1], q[k, 2] = s0, s1, s2
            _rate_of_step(q, qd, qdd, v, k, dt, rmax, amax)
        gap = max(abs(tk[0] - q[k, 0]), abs(tk[1] - q[k, 1]), abs(tk[2] - q[k, 2]))
        blocked = blocked + 1 if held and gap > PLAN_FAR else 0
        if blocked >= PLAN_AFTER and k >= next_try and pose_ok(q[k, 0], q[k, 1], q[k, 2], geom, lims, W):
            if grid.shape[0] == 1:
                grid = np.zeros((PLAN_NR, PLAN_NP, PLAN_NR), dtype=np.uint8)
                g_len = np.empty(PLAN_NR * PLAN_NP * PLAN_NR)
                parent = np.empty(PLAN_NR * PLAN_NP * PLAN_NR, dtype=np.int64)
            nw, jt = plan_intercept(k, q_target, off, q[k], grid, geom, lims, W, g_len, parent, way, prate)
            if nw >= 2:
                plans += 1
                k_plan = k
                for m in (0, 2):  # the turns the path arrives in (its end: a target sample's pose)
                    off[m] = off[m] + 2.0 * math.pi * round((way[nw - 1, m] - q_target[jt, m] - off[m]) / (2.0 * math.pi))
                n_way = nw
                wi = 1
                s_along = 0.0
                v_along = 0.0
                for m in range(3):
                    v[m] = 0.0
            else:
                failed += 1
                next_try = k + PLAN_RETRY
            blocked = 0
    return plans, failed
