"""One state per call: the single-state kernels behind the public functions' fast paths (internal).

A user's own loop (an integrator, an MPC, a device driver) calls ``pw.forward_dynamics``,
``pw.jacobian``, ... with one state at a time.  There the cost is not the arithmetic (a few
hundred flops) but the Python around it, so each public function has a fast path that makes
exactly one call into one of these kernels: the kernel checks the numbers itself (finite,
within the bounds of :mod:`parawrist.tolerances`, away from gimbal lock, inside the stroke) and
answers only when the checked path would have accepted the same input; any other input gets
status ``FALLBACK`` and nothing written, and the public function then takes its checked path,
which raises the error (or, for an input only the checked path can judge, answers).

Each kernel computes with the same primitives, in the same order, as the batched kernels
(:func:`parawrist._core.newton.ik_batch`, :func:`parawrist._core.feasibility.pose_check`,
:func:`parawrist._core.dynamics.accelerations`, ...), so their answers are bit-identical to the
batched path's.  The exceptions, whose batched path is plain NumPy (different summation order,
LAPACK solves), agree to rounding: :func:`inverse_dynamics_one` and :func:`mass_matrix_one`
(``tests/test_single_state.py`` bounds the difference); :func:`fk_all_one` sums the DFT directly
where the batch uses pocketfft, and both polish with the same Newton kernel, which stops at the
leg tolerance: most modes agree to 1e-13 rad, all to ~1e-11 rad (a 1-ulp change of the
polynomial's coefficients moves the batch's own modes as much).

Packs (read-only 1-D float64 arrays, one per design and bodies, built once by the builders below
and cached by the public functions):

Kinematics pack ``(KIN_SIZE,)``
    ``[GEO:GEO + 21]`` the geometry pack of :mod:`.layout` (rows ``a``, ``b``, ``p``) flattened;
    ``[LIM:LIM + LIMITS_SIZE]`` the feasibility limits pack.
Dynamics pack ``(DYN_SIZE,)``
    ``[GEO:GEO + 21]`` the geometry; the bodies of :class:`parawrist._core.dynamics.Bodies`:
    ``[M1] [IT1] [L1]`` cylinder mass, transverse inertia, centre of mass from A_i;
    ``[M2] [IT2] [LP2]`` the piston's (centre of mass back from B_i); ``[MP]`` platform mass,
    ``[CP:CP + 3]`` its centre of mass, ``[IP:IP + 9]`` its inertia about P (row-major, platform
    frame), ``[G:G + 3]`` gravity (base frame); the envelope ``[FMAX] [VMAX]`` and the stroke
    ``[DMIN] [DMAX]``.  SI units throughout.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..tolerances import (
    EULER_LOCK,
    GIMBAL_LOCK,
    JACOBIAN_SINGULAR,
    MAX_ACCEL,
    MAX_LEG,
    MAX_LEG_FORCE,
    MAX_POSE_ANGLE,
    MAX_RATE,
    STROKE_TOL,
)
from .dynamics import (
    E_,
    H_,
    J_,
    M_,
    R_,
    W_,
    Bodies,
    Geometry,
    Plant,
    accelerations,
    euler_mass,
    new_dyn_work,
    omega_dynamics,
    omega_state,
)
from .feasibility import new_pose_work, pose_check
from .jit import njit, njit_inline
from .layout import GEOMETRY_ROWS, LIMITS_SIZE, geometry
from .legs import leg_jacobian, leg_lengths
from .measures import sv3
from .newton import NEWTON_WORK_ROWS, newton_so3
from .so3 import euler_rate_dot_times, euler_to_matrix, solve3

#: Status of a single-state kernel: answered, or the input is for the checked path.
OK, FALLBACK = 0, -1

# --- pack layouts ------------------------------------------------------------------------------
GEO = 0
_GEO_SIZE = 3 * GEOMETRY_ROWS
LIM = GEO + _GEO_SIZE
KIN_SIZE = LIM + LIMITS_SIZE
M1, IT1, L1, M2, IT2, LP2, MP = range(_GEO_SIZE, _GEO_SIZE + 7)
CP = MP + 1
IP = CP + 3
G = IP + 9
FMAX, VMAX, DMIN, DMAX = range(G + 3, G + 7)
DYN_SIZE = DMAX + 1

#: An inverse-dynamics state whose closed-form inverse condition number is below this many times
#: JACOBIAN_SINGULAR goes to the checked path, whose LAPACK SVD decides (the two estimates differ
#: by far less than this factor, so the decision is the checked path's).
_SINGULAR_MARGIN = 4.0


def pack_kinematics(geom: NDArray[np.float64], lims: NDArray[np.float64]) -> NDArray[np.float64]:
    """The read-only kinematics pack of a geometry pack (7, 3) and a limits pack (module docstring)."""
    pk = np.empty(KIN_SIZE)
    pk[GEO:GEO + _GEO_SIZE] = np.asarray(geom, dtype=np.float64).ravel()
    pk[LIM:LIM + LIMITS_SIZE] = lims
    pk.setflags(write=False)
    return pk


def pack_dynamics(geom: NDArray[np.float64], bodies: Bodies, fmax: float, vmax: float, dmin: float,
                  dmax: float) -> NDArray[np.float64]:
    """The read-only dynamics pack of a geometry pack, a :class:`Bodies` record, the envelope and the stroke."""
    pk = np.empty(DYN_SIZE)
    pk[GEO:GEO + _GEO_SIZE] = np.asarray(geom, dtype=np.float64).ravel()
    pk[M1], pk[IT1], pk[L1] = bodies.m1, bodies.It1, bodies.l1
    pk[M2], pk[IT2], pk[LP2], pk[MP] = bodies.m2, bodies.It2, bodies.lp2, bodies.mP
    pk[CP:CP + 3] = bodies.cP
    pk[IP:IP + 9] = np.asarray(bodies.IP, dtype=np.float64).ravel()
    pk[G:G + 3] = bodies.g
    pk[FMAX], pk[VMAX], pk[DMIN], pk[DMAX] = fmax, vmax, dmin, dmax
    pk.setflags(write=False)
    return pk


class PackCache:
    """Packs built once per object (a design, or a design and its bodies), looked up by identity.

    ``get(obj, other, build)`` returns the pack cached for exactly ``obj`` and ``other`` (``other``
    may be None), building it with ``build(obj, other)`` on a miss.  Identity, not equality: a
    lookup is a dict access and a weak-reference test (~0.1 us), where hashing a design's 21
    fields would cost more than the kernels.  A failing ``build`` caches nothing, so its error is
    raised again on the next call.  Entries die with their objects; at most ``size`` are kept.
    """

    __slots__ = ("_d", "_size")

    def __init__(self, size: int = 256) -> None:
        self._size = size
        self._d: dict[Any, tuple[weakref.ref[Any], weakref.ref[Any] | None, Any]] = {}

    def get(self, obj: Any, other: Any, build: Callable[[Any, Any], Any]) -> Any:
        hit = self._d.get(id(obj) if other is None else (id(obj), id(other)))
        if hit is not None and hit[0]() is obj and (other is None or hit[1]() is other):  # type: ignore[misc]
            return hit[2]
        value = build(obj, other)
        if len(self._d) >= self._size:
            self._d.clear()
        key = id(obj) if other is None else (id(obj), id(other))
        self._d[key] = (weakref.ref(obj), None if other is None else weakref.ref(other), value)
        return value


# --- kernels -----------------------------------------------------------------------------------
@njit_inline
def _finite3(x):
    return math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])


@njit_inline
def _within(x, bound):
    """``max |x_i| <= bound`` for a finite (3,) ``x`` (the checked path's ``vectors(..., bound)``)."""
    return max(max(x[0], x[1], x[2]), -min(x[0], x[1], x[2])) <= bound


@njit_inline
def _angles3(q):
    """A finite orientation (3,) within MAX_POSE_ANGLE (the checked path's ``as_angles``)."""
    return _finite3(q) and _within(q, MAX_POSE_ANGLE)


@njit_inline
def _kin_geometry(pk):
    g = pk[GEO:GEO + _GEO_SIZE].reshape((GEOMETRY_ROWS, 3))
    return geometry(g)


@njit_inline
def _plant(pk, limit):
    a, b, p = _kin_geometry(pk)
    bodies = Bodies(pk[M1], pk[IT1], pk[L1], pk[M2], pk[IT2], pk[LP2], pk[MP], pk[CP:CP + 3],
                    pk[IP:IP + 9].reshape((3, 3)), pk[G:G + 3])
    return Plant(Geometry(a, b, p), bodies, pk[FMAX], pk[VMAX], limit, pk[DMIN], pk[DMAX])


@njit_inline
def _state_ok(q, pk, stroke):
    """The checks of ``dynamics.check_state`` on one finite ``q``: away from gimbal lock, and
    (``stroke``) every leg within the stroke up to STROKE_TOL."""
    if abs(math.cos(q[1])) < EULER_LOCK:
        return False
    if stroke:
        a, b, p = _kin_geometry(pk)
        d = np.empty(3)
        leg_lengths(q[0], q[1], q[2], a, b, p, d)
        lo, hi = pk[DMIN] - STROKE_TOL, pk[DMAX] + STROKE_TOL
        for i in range(3):
            if d[i] < lo or d[i] > hi:
                return False
    return True


@njit
def ik_one(q, geom, out):
    """Leg lengths (Eq. 2) of one finite pose ``q`` (3,) rad into ``out`` (3,) m; FALLBACK if not finite."""
    if not _angles3(q):
        return FALLBACK
    a, b, p = geometry(geom)
    leg_lengths(q[0], q[1], q[2], a, b, p, out)
    return OK


@njit
def jacobian_one(q, geom, out):
    """The Jacobian of Eq. 5 (rows ``(R b_i) x s_i``, m) of one finite pose into ``out`` (3, 3)."""
    if not _angles3(q):
        return FALLBACK
    a, b, p = geometry(geom)
    R = np.empty((3, 3))
    d = np.empty(3)
    euler_to_matrix(q[0], q[1], q[2], R)
    leg_jacobian(R, a, b, p, out, d)
    return OK


@njit
def feasible_one(q, pk, out):
    """The three conditions of §5 at one finite pose: ``out`` (4,) = stroke, joint angle, no
    collision (1.0 / 0.0) and the clearance (m), as :func:`parawrist._core.feasibility.feasible_batch`."""
    if not _angles3(q):
        return FALLBACK
    W = new_pose_work()
    s_ok, a_ok, gap = pose_check(q[0], q[1], q[2], pk[GEO:GEO + _GEO_SIZE].reshape((GEOMETRY_ROWS, 3)),
                                 pk[LIM:LIM + LIMITS_SIZE], W)
    out[0] = 1.0 if s_ok else 0.0
    out[1] = 1.0 if a_ok else 0.0
    out[2] = 1.0 if gap > 0.0 else 0.0
    out[3] = gap
    return OK


@njit
def forward_dynamics_one(q, qd, tau, pk, limit, out):
    """Euler-angle accelerations (rad/s^2) of one state under leg forces ``tau`` (N) into ``out`` (3,).

    The checks of ``pw.forward_dynamics`` (finite, ``|qd| <= MAX_RATE``, ``|tau| <= MAX_LEG_FORCE``,
    away from gimbal lock, within the stroke), then :func:`parawrist._core.dynamics.accelerations`.
    """
    if not (_angles3(q) and _finite3(qd) and _finite3(tau)):
        return FALLBACK
    if not (_within(qd, MAX_RATE) and _within(tau, MAX_LEG_FORCE) and _state_ok(q, pk, True)):
        return FALLBACK
    ws = new_dyn_work()
    accelerations(_plant(pk, limit), q, qd, tau, ws, out)
    return OK


@njit
def inverse_dynamics_one(q, qd, qdd, pk, stroke, out):
    """Leg forces (N) that produce the motion ``(q, qd, qdd)`` into ``out`` (3,) (Eq. 6-14 in the
    compiled form ``J^T tau = M_w w_dot + h_w``, ``w_dot = E qdd + E_dot qd``).

    The checks of ``pw.inverse_dynamics`` (finite, ``|qd| <= MAX_RATE``, ``|qdd| <= MAX_ACCEL``, away
    from gimbal lock, within the stroke when ``stroke``); FALLBACK too near a singular Jacobian,
    where the checked path's SVD decides.
    """
    if not (_angles3(q) and _finite3(qd) and _finite3(qdd)):
        return FALLBACK
    if not (_within(qd, MAX_RATE) and _within(qdd, MAX_ACCEL) and _state_ok(q, pk, stroke)):
        return FALLBACK
    plant = _plant(pk, False)
    ws = new_dyn_work()
    omega_state(q, qd, ws)
    omega_dynamics(plant.geo, plant.bodies, ws.mat[R_], ws.vec[W_], ws)
    J, M, h, E = ws.mat[J_], ws.mat[M_], ws.vec[H_], ws.mat[E_]
    s1, s2, s3, det = sv3(J)
    if not s3 > _SINGULAR_MARGIN * JACOBIAN_SINGULAR * s1:
        return FALLBACK
    ed = np.empty(3)
    euler_rate_dot_times(q, qd, ed)
    wd = np.empty(3)
    for i in range(3):
        wd[i] = E[i, 0] * qdd[0] + E[i, 1] * qdd[1] + E[i, 2] * qdd[2] + ed[i]
    gen = np.empty(3)
    for i in range(3):
        gen[i] = M[i, 0] * wd[0] + M[i, 1] * wd[1] + M[i, 2] * wd[2] + h[i]
    Jt = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Jt[i, j] = J[j, i]
    solve3(Jt, gen, out)
    return OK


@njit
def mass_matrix_one(q, pk, out):
    """``M(q) = E^T M_w E`` of Eq. 18 (kg m^2) at one finite pose away from gimbal lock into ``out`` (3, 3)."""
    if not _angles3(q) or abs(math.cos(q[1])) < EULER_LOCK:
        return FALLBACK
    plant = _plant(pk, False)
    ws = new_dyn_work()
    zero = np.zeros(3)
    omega_state(q, zero, ws)
    omega_dynamics(plant.geo, plant.bodies, ws.mat[R_], ws.vec[W_], ws)
    euler_mass(ws.mat[M_], ws.mat[E_], np.empty((3, 3)), out)
    return OK


# --- all assembly modes of one leg set ----------------------------------------------------------
#: The thresholds of ``kinematics.forward.polynomial`` (the batched reference): |z| within 1 +- this
#: is a candidate root; polished rotations closer than this (rad) are one mode; a leading
#: coefficient below this fraction of the largest is degenerate (the checked path strips it).
MODE_UNIT_GATE = 1e-3
MODE_SAME = 1e-7
MODE_DEGENERATE = 1e-10
#: Relative slack of the circles' reach tests (a leg set at the edge of an assembly still has it).
MODE_SLACK = 1e-9
#: DFT size of the degree-8 polynomial's coefficients: > 2 * 4, so the 16-point DFT of a degree-4
#: trigonometric polynomial is exact.
MODE_NFFT = 16


@njit_inline
def _circle(legs, u, nu, rp, j, uh, f, g):
    """Circle C_j of leg ``j`` (``circles``): its axis ``uh``, basis ``f``, ``g`` into (3,) arrays; returns (kappa, rho)."""
    for c in range(3):
        uh[c] = u[j, c] / nu[j]
    k = (legs[j] * legs[j] - nu[j] * nu[j] - rp * rp) / (2.0 * rp)
    kap = k / nu[j]
    # f = z x uh / |z x uh|, g = uh x f (the cross products of ``circles`` with z = (0, 0, 1))
    f0 = 0.0 * uh[2] - 1.0 * uh[1]
    f1 = 1.0 * uh[0] - 0.0 * uh[2]
    f2 = 0.0 * uh[1] - 0.0 * uh[0]
    fn = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    f[0], f[1], f[2] = f0 / fn, f1 / fn, f2 / fn
    g[0] = uh[1] * f[2] - uh[2] * f[1]
    g[1] = uh[2] * f[0] - uh[0] * f[2]
    g[2] = uh[0] * f[1] - uh[1] * f[0]
    r = 1.0 - kap * kap
    return kap, math.sqrt(r if r > 0.0 else 0.0)


@njit_inline
def _mode_system(C, t, e1):
    """``e1(t)`` (3,) on circle C_1 and the coefficients ``(a1, b1, r1, a2, b2, r2)`` of the two
    equations linear in ``(cos s, sin s)`` (``polynomial._linear_system``).  ``C`` (3, 11): per
    relabelled leg ``uh``, ``f``, ``g``, ``kappa``, ``rho``."""
    ct, st = math.cos(t), math.sin(t)
    k0, r0 = C[0, 9], C[0, 10]
    for c in range(3):
        e1[c] = k0 * C[0, c] + r0 * (ct * C[0, 3 + c] + st * C[0, 6 + c])
    k1, r2 = C[1, 9], C[1, 10]
    c20, c21, c22 = k1 * C[1, 0], k1 * C[1, 1], k1 * C[1, 2]
    a1 = r2 * (e1[0] * C[1, 3] + e1[1] * C[1, 4] + e1[2] * C[1, 5])
    b1 = r2 * (e1[0] * C[1, 6] + e1[1] * C[1, 7] + e1[2] * C[1, 8])
    r1 = -0.5 - (e1[0] * c20 + e1[1] * c21 + e1[2] * c22)
    a2 = r2 * (C[1, 3] * C[2, 0] + C[1, 4] * C[2, 1] + C[1, 5] * C[2, 2])
    b2 = r2 * (C[1, 6] * C[2, 0] + C[1, 7] * C[2, 1] + C[1, 8] * C[2, 2])
    rr2 = (-C[2, 9] - (e1[0] * C[2, 0] + e1[1] * C[2, 1] + e1[2] * C[2, 2])
           - (c20 * C[2, 0] + c21 * C[2, 1] + c22 * C[2, 2]))
    return a1, b1, r1, a2, b2, rr2


@njit
def _rotation_angle(A, B):
    """Angle (rad) of ``A^T B`` (``rotations.rotation_angle``)."""
    tr = 0.0
    for i in range(3):
        for j in range(3):
            tr += A[i, j] * B[i, j]
    c = min(max((tr - 1.0) / 2.0, -1.0), 1.0)
    Rr = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Rr[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]
    x, y, z = Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1]
    return math.atan2(0.5 * math.sqrt(x * x + y * y + z * z), c)


@njit
def _euler_zyx(R, out):
    """ZYX angles of a rotation (``rotations.euler_from_matrix_unchecked``, no unwrapping)."""
    s = min(max(-R[2, 0], -1.0), 1.0)
    cp = math.hypot(R[2, 1], R[2, 2])
    if cp < GIMBAL_LOCK:
        out[0] = 0.0
        out[1] = math.asin(s)
        out[2] = math.atan2(-R[0, 1], R[1, 1])
    else:
        out[0] = math.atan2(R[2, 1], R[2, 2])
        out[1] = math.atan2(-R[2, 0], cp)
        out[2] = math.atan2(R[1, 0], R[0, 0])


@njit_inline
def _cofactors(X, C):
    """Cofactor matrix of a 3x3 ``X`` into ``C`` (``X^-T = C / det X``); returns ``det X``."""
    C[0, 0] = X[1, 1] * X[2, 2] - X[1, 2] * X[2, 1]
    C[0, 1] = X[1, 2] * X[2, 0] - X[1, 0] * X[2, 2]
    C[0, 2] = X[1, 0] * X[2, 1] - X[1, 1] * X[2, 0]
    C[1, 0] = X[0, 2] * X[2, 1] - X[0, 1] * X[2, 2]
    C[1, 1] = X[0, 0] * X[2, 2] - X[0, 2] * X[2, 0]
    C[1, 2] = X[0, 1] * X[2, 0] - X[0, 0] * X[2, 1]
    C[2, 0] = X[0, 1] * X[1, 2] - X[0, 2] * X[1, 1]
    C[2, 1] = X[0, 2] * X[1, 0] - X[0, 0] * X[1, 2]
    C[2, 2] = X[0, 0] * X[1, 1] - X[0, 1] * X[1, 0]
    return X[0, 0] * C[0, 0] + X[0, 1] * C[0, 1] + X[0, 2] * C[0, 2]


@njit
def _inverse3(X, out):
    """``out = X^-1`` of a regular 3x3 matrix (adjugate)."""
    C = np.empty((3, 3))
    det = _cofactors(X, C)
    for i in range(3):
        for j in range(3):
            out[i, j] = C[j, i] / det


#: Iterations of the polar decomposition: from the candidates' near-orthogonal matrices it
#: converges (quadratically) in 3-6; more only for a matrix far from any rotation.
_POLAR_ITER = 60


@njit
def _nearest_rotation(M, out):
    """The rotation nearest to ``M`` (its polar factor ``U V^T``, as ``platform_rotation``'s SVD
    gives it) by Newton's iteration ``X <- (X + X^-T) / 2``, into ``out``.  False when ``det M <= 0``
    or the iteration does not settle (the checked path's SVD handles those)."""
    X = np.empty((3, 3))
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            X[i, j] = M[i, j]
    for _ in range(_POLAR_ITER):
        det = _cofactors(X, C)
        if not det > 0.0:
            return False
        change = 0.0
        for i in range(3):
            for j in range(3):
                y = 0.5 * (X[i, j] + C[i, j] / det)
                change = max(change, abs(y - X[i, j]))
                X[i, j] = y
        if change <= 4e-16:
            for i in range(3):
                for j in range(3):
                    out[i, j] = X[i, j]
            return True
    return False


@njit
def fk_all_one(legs, geom, rp, opt, q_out, res_out):
    """Every real assembly mode of one leg set (``kinematics.forward.polynomial.fk_all_batch`` for one row).

    ``legs`` (3,) m, ``geom`` the geometry pack, ``rp`` the platform radius (m), ``opt`` the Newton
    options.  Writes the modes' angles (rad, sorted by yaw, pitch, roll) into the first rows of
    ``q_out`` (8, 3) and their leg residuals (m) into ``res_out`` (8,); returns their number (0: no
    assembly), or FALLBACK for input the checked path must judge (legs not finite, not positive or
    above MAX_LEG; a degenerate leading coefficient; a candidate too far from a rotation).
    """
    for i in range(3):
        if not (legs[i] > 0.0 and legs[i] <= MAX_LEG):
            return FALLBACK
    a, b, p = geometry(geom)
    u = np.empty((3, 3))
    nu = np.empty(3)
    for i in range(3):
        for c in range(3):
            u[i, c] = p[c] - a[i, c]
        nu[i] = math.sqrt(u[i, 0] * u[i, 0] + u[i, 1] * u[i, 1] + u[i, 2] * u[i, 2])
    for i in range(3):  # a leg that cannot reach the platform sphere: no assembly
        slack = MODE_SLACK * (nu[i] + rp)
        if not (legs[i] <= nu[i] + rp + slack and legs[i] >= abs(nu[i] - rp) - slack):
            return 0
    # relabel cyclically so that the smallest circle is last (``fk_all_batch``)
    C = np.empty((3, 11))  # per relabelled leg: uh, f, g, kappa, rho
    reach = True
    last = 0
    rho_min = np.inf
    for j in range(3):
        kap, rho = _circle(legs, u, nu, rp, j, C[0, 0:3], C[0, 3:6], C[0, 6:9])
        if not abs(kap) <= 1.0 + MODE_SLACK:
            reach = False
        if rho < rho_min:
            rho_min, last = rho, j
    shift = (last + 1) % 3
    order = np.empty(3, dtype=np.int64)
    for j in range(3):
        order[j] = (shift + j) % 3
        kap, rho = _circle(legs, u, nu, rp, order[j], C[j, 0:3], C[j, 3:6], C[j, 6:9])
        C[j, 9], C[j, 10] = kap, rho
    # P(t) at 16 angles, its exact 16-point DFT: the coefficients of z^4 P(z), highest power first
    e1 = np.empty(3)
    P = np.empty(MODE_NFFT)
    for m in range(MODE_NFFT):
        a1, b1, r1, a2, b2, r2 = _mode_system(C, 2.0 * np.pi * m / MODE_NFFT, e1)
        N1 = r1 * b2 - r2 * b1
        N2 = a1 * r2 - a2 * r1
        D = a1 * b2 - a2 * b1
        P[m] = N1 * N1 + N2 * N2 - D * D
    coef = np.empty(9, dtype=np.complex128)
    for idx in range(9):
        k = 4 - idx
        acc = 0.0 + 0.0j
        for m in range(MODE_NFFT):
            acc += P[m] * complex(math.cos(2.0 * np.pi * k * m / MODE_NFFT), -math.sin(2.0 * np.pi * k * m / MODE_NFFT))
        coef[idx] = acc / MODE_NFFT
    scale = 0.0
    for idx in range(9):
        scale = max(scale, abs(coef[idx]))
    if scale == 0.0 or not abs(coef[0]) > MODE_DEGENERATE * scale:
        return FALLBACK
    comp = np.zeros((8, 8), dtype=np.complex128)
    for j in range(8):
        comp[0, j] = -coef[j + 1] / coef[0]
    for j in range(1, 8):
        comp[j, j - 1] = 1.0
    roots = np.linalg.eigvals(comp)
    # candidate rotations from the unit-circle roots, polished by Newton on SO(3)
    W = np.empty((NEWTON_WORK_ROWS, 3))
    Rs = np.empty((8, 3, 3))
    ok = np.zeros(8, dtype=np.bool_)
    res = np.zeros(8)
    V = np.empty((3, 3))
    for j in range(2):
        for c in range(3):
            V[c, j] = b[order[j], c] / rp
    V[0, 2], V[1, 2], V[2, 2] = 0.0, 0.0, 1.0
    Vinv = np.empty((3, 3))
    _inverse3(V, Vinv)
    Rc = np.empty((3, 3))
    sin120 = math.sin(2.0 * np.pi / 3.0)
    for j in range(8):
        z = roots[j]
        if not (reach and abs(abs(z) - 1.0) < MODE_UNIT_GATE):
            continue
        t = math.atan2(z.imag, z.real)
        a1, b1, r1, a2, b2, r2 = _mode_system(C, t, e1)
        best, best_err = 0.0, np.inf
        for e in range(2):
            aa, bb, rr = (a1, b1, r1) if e == 0 else (a2, b2, r2)
            hh = math.hypot(aa, bb)
            phi = math.atan2(bb, aa)
            w = math.acos(min(max(rr / (hh if hh > 0 else 1.0), -1.0), 1.0))
            for sgn in range(2):
                sv = phi + w if sgn == 0 else phi - w
                cs, ss = math.cos(sv), math.sin(sv)
                err = (a1 * cs + b1 * ss - r1) ** 2 + (a2 * cs + b2 * ss - r2) ** 2
                if err < best_err:
                    best, best_err = sv, err
        cb, sb = math.cos(best), math.sin(best)
        k1, rh1 = C[1, 9], C[1, 10]
        e2 = np.empty(3)
        for c in range(3):
            e2[c] = k1 * C[1, c] + rh1 * (cb * C[1, 3 + c] + sb * C[1, 6 + c])
        n0 = (e1[1] * e2[2] - e1[2] * e2[1]) / sin120
        n1 = (e1[2] * e2[0] - e1[0] * e2[2]) / sin120
        n2 = (e1[0] * e2[1] - e1[1] * e2[0]) / sin120
        for r in range(3):
            x0, x1, x2 = e1[r], e2[r], (n0, n1, n2)[r]
            for c in range(3):
                Rc[r, c] = x0 * Vinv[0, c] + x1 * Vinv[1, c] + x2 * Vinv[2, c]
        if not _nearest_rotation(Rc, Rs[j]):
            return FALLBACK
        conv, it, rj = newton_so3(Rs[j], legs, geom, opt, W)
        ok[j] = conv
        res[j] = rj
    # distinct modes in root order, then sorted by yaw, pitch, roll (stable)
    kept = np.empty(8, dtype=np.int64)
    n = 0
    for j in range(8):
        if not ok[j]:
            continue
        new = True
        for i in range(n):
            if not _rotation_angle(Rs[j], Rs[kept[i]]) > MODE_SAME:
                new = False
                break
        if new:
            kept[n] = j
            n += 1
    qs = np.empty((8, 3))
    for i in range(n):
        _euler_zyx(Rs[kept[i]], qs[i])
    perm = np.empty(8, dtype=np.int64)
    for i in range(n):  # insertion sort on (yaw, pitch, roll), stable like np.lexsort
        perm[i] = i
        k = i
        while k > 0:
            x, y = qs[perm[k]], qs[perm[k - 1]]
            if x[2] < y[2] or (x[2] == y[2] and (x[1] < y[1] or (x[1] == y[1] and x[0] < y[0]))):
                perm[k], perm[k - 1] = perm[k - 1], perm[k]
                k -= 1
            else:
                break
    for i in range(n):
        for c in range(3):
            q_out[i, c] = qs[perm[i], c]
        res_out[i] = res[kept[perm[i]]]
    return n


__all__ = [
    "OK", "FALLBACK", "GEO", "LIM", "KIN_SIZE", "M1", "IT1", "L1", "M2", "IT2", "LP2", "MP", "CP", "IP", "G",
    "FMAX", "VMAX", "DMIN", "DMAX", "DYN_SIZE", "pack_kinematics", "pack_dynamics", "PackCache",
    "ik_one", "jacobian_one", "feasible_one", "forward_dynamics_one", "inverse_dynamics_one", "mass_matrix_one",
    "MODE_UNIT_GATE", "MODE_SAME", "MODE_DEGENERATE", "fk_all_one",
]
