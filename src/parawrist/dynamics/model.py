"""Dynamics of the 3-SPS-1S wrist (paper §7-9): virtual work, Euler-Lagrange form, forward dynamics.

Bodies (:mod:`.bodies`): the platform (disc + payload) rotating about the fixed
point P, and per leg a cylinder (centre of mass at ``l1 = Lc/2`` from A_i) and a
piston (at ``l2 = d_i - Lp/2``) that share the leg's angular velocity; legs do
not spin about their axis.

Leg kinematics, with ``b_i = R b_i^P`` measured from **P** (the paper's Eq. 5
text says "from O"; only from P is ``w x b_i`` the velocity of B_i), ``v_B = w x b``,
``a_B = w_dot x b + w x (w x b)``, ``s`` the leg's unit vector and ``d`` its length:

    d_dot  = s . v_B                       s_dot  = (v_B - d_dot s) / d
    w_leg  = s x s_dot                     d_ddot = s . a_B + (|v_B|^2 - d_dot^2) / d
    s_ddot = (a_B - d_ddot s - 2 d_dot s_dot) / d      alpha_leg = s x s_ddot
    v_1 = l1 s_dot,  a_1 = l1 s_ddot       v_2 = d_dot s + l2 s_dot
    a_2 = d_ddot s + 2 d_dot s_dot + l2 s_ddot

All velocities are linear in the platform's angular velocity ``w``: ``v = J_v w``.
Virtual work (Eq. 6-11) then gives, with each body's required force
``F = m (a - g)`` and torque ``N = I_t alpha`` (transverse inertia; the legs'
``w x I w`` vanishes because ``w_leg`` is perpendicular to the leg axis):

    J^T tau = N_p + sum_i ( J_1i^T F_1i + J_2i^T F_2i + J_wi^T N_i )
    N_p     = I_A w_dot + w x I_A w - (R c_P) x m_P g        (Eq. 12, platform)

which is ``M_w(R) w_dot + h_w(R, w) = J^T tau``.  In Euler-angle coordinates
(``w = E q_dot``, ``w_dot = E q_ddot + E_dot q_dot``) this is Eq. 18,

    M(q) q_ddot + C(q, q_dot) q_dot + K(q) = J_q^T tau,   J_q = J E,
    M = E^T M_w E,   C q_dot + K = E^T (M_w E_dot q_dot + h_w),   K = E^T h_w|_{w=0},

with ``C`` the Christoffel-symbol matrix of ``M`` (so ``M_dot - 2C`` is
skew-symmetric); its derivatives ``dM/dq`` are taken by complex-step
differentiation of this module's complex-safe ``M``, exact to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from .._core import dynamics as _kd
from .._core import single as _single
from .._validate import angles3_or_none, as_angles, flag, vec3_or_none
from ..design import Design, as_design
from ..errors import SingularPoseError, UnreachableError
from ..kinematics.inverse import ik, leg_geometry
from ..rotations import euler_rate_array, euler_rate_matrix_dot, rotation_array
from ..tolerances import EULER_LOCK, JACOBIAN_SINGULAR, MAX_ACCEL, MAX_LEG_FORCE, MAX_RATE, STROKE_TOL
from ._checks import vectors
from .bodies import MassModel, bodies_arg, mass_model

__all__ = [
    "plant_record", "DynamicsTerms", "LegWrenches", "check_state", "mass_matrix", "coriolis_matrix", "gravity_vector",
    "euler_lagrange", "inverse_dynamics", "inverse_dynamics_wrenches", "forward_dynamics",
    "forward_dynamics_simplified", "omega_dynamics", "kinetic_energy", "potential_energy",
]



def _bodies(design: Design, bodies: MassModel | None, name: str = "bodies") -> MassModel:
    checked = bodies_arg(bodies, name)
    return mass_model(design) if checked is None else checked


def plant_record(design: Design, bodies: MassModel | _kd.Bodies | None = None, *, limits: bool = True,
                 name: str = "bodies") -> _kd.Plant:
    """The compiled kernels' record of a plant: the design's geometry, ``bodies`` (default
    :func:`mass_model`; or an already built record), the actuator envelope (applied when ``limits``)
    and the stroke.  ``name`` is the bodies argument's name in error messages."""
    geo = _kd.Geometry(np.array(design.a, dtype=np.float64), np.array(design.b, dtype=np.float64),
                       np.array(design.p, dtype=np.float64))
    rec = bodies if isinstance(bodies, _kd.Bodies) else _bodies(design, bodies, name).record()
    return _kd.Plant(geo, rec, float(design.max_force), float(design.max_speed), bool(limits),
                     float(design.stroke[0]), float(design.stroke[1]))


#: The single-state dynamics pack (``_core.single``) of each design, or design and bodies.
_DYN_PACKS = _single.PackCache()


def _build_dynamics_pack(design: Design, bodies: MassModel | None) -> npt.NDArray[np.float64]:
    plant = plant_record(design, bodies)
    return _single.pack_dynamics(design.packed_geometry, plant.bodies, plant.fmax, plant.vmax, plant.dmin,
                                 plant.dmax)


def _dynamics_pack(design: Any, bodies: Any) -> npt.NDArray[np.float64] | None:
    """The dynamics pack of the fast paths, or None when the arguments are for the checked path
    (not exactly a Design and None or a MassModel, or bodies that cannot be built: the checked
    path raises its own error, in its own order)."""
    if type(design) is not Design or not (bodies is None or type(bodies) is MassModel):
        return None
    try:
        return _DYN_PACKS.get(design, bodies, _build_dynamics_pack)
    except (ValueError, TypeError):
        return None


#: The magnitude bound and unit of each named state array (``check_state``'s ``more`` and ``qd``).
_BOUNDS = {"qd": (MAX_RATE, "rad/s"), "qdd": (MAX_ACCEL, "rad/s^2"), "tau": (MAX_LEG_FORCE, "N")}
_NO_RATES = object()


@overload
def check_state(design: Design, q: npt.ArrayLike, *, stroke: bool = True, names: tuple[str, str] = ("q", "qd"),
                **more: npt.ArrayLike) -> npt.NDArray[np.float64]: ...


@overload
def check_state(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, *, stroke: bool = True,
                names: tuple[str, str] = ("q", "qd"), **more: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], ...]: ...


def check_state(design: Design, q: npt.ArrayLike, qd: Any = _NO_RATES, *, stroke: bool = True,
                names: tuple[str, str] = ("q", "qd"),
                **more: npt.ArrayLike) -> npt.NDArray[np.float64] | tuple[npt.NDArray[np.float64], ...]:
    """Validate a state: finite ``(..., 3)`` arrays, away from gimbal lock, legs within the stroke.

    Angles are bounded by :data:`~parawrist.tolerances.MAX_POSE_ANGLE` (1e6 rad, the bound of every
    orientation: beyond it float64 does not hold the pose meant).

    Returns ``q``, or, when ``qd`` is passed (``None`` is refused), ``(q, qd, *more)`` broadcast
    together: ``more`` are further named ``(..., 3)`` arrays of the state (``qdd=...``,
    ``tau=...``), validated under their names.  ``names`` are the names of the ``q`` and ``qd``
    arguments in the messages (``("q0", "qd0")`` for a simulator's start).  Rates, accelerations
    and forces are bounded by :data:`~parawrist.tolerances.MAX_RATE`, ``MAX_ACCEL`` and
    ``MAX_LEG_FORCE`` (beyond them the dynamics overflow).

    Raises
    ------
    ValueError
        Non-finite, too large or wrongly shaped input.
    SingularPoseError
        ``|cos(pitch)| < EULER_LOCK`` (1e-6) (the Euler-angle coordinates break down).
    UnreachableError
        A leg outside ``design.stroke`` (when ``stroke`` is True).
    """
    qn, qdn = names
    q = as_angles(q, qn)
    if (abs(math.cos(q[1])) < EULER_LOCK) if q.ndim == 1 else np.any(np.abs(np.cos(q[..., 1])) < EULER_LOCK):
        raise SingularPoseError(f"{qn}: pitch is at +-90 deg, where the ZYX Euler angles (and E(q)) are singular")
    if stroke:
        d = ik(design, q)
        lo, hi = design.stroke
        bad = (d < lo - STROKE_TOL) | (d > hi + STROKE_TOL)
        if np.any(bad):
            k = np.argwhere(bad)[0]
            raise UnreachableError(
                f"{qn}: leg {k[-1] + 1} would be {d[tuple(k)]:.5f} m long, outside the stroke [{lo}, {hi}] m"
            )
    if qd is _NO_RATES:
        return q
    arrays = [q, vectors(qd, qdn, *_BOUNDS["qd"])] + [vectors(v, name, *_BOUNDS.get(name, (None, "")))
                                                       for name, v in more.items()]
    if all(a.shape == q.shape for a in arrays):
        return tuple(arrays)
    try:
        return tuple(np.broadcast_arrays(*arrays))
    except ValueError:
        raise ValueError(f"{', '.join((qn, qdn, *more))}: shapes {[a.shape for a in arrays]} do not broadcast together"
                         ) from None


# ------------------------------------------------------------------ complex-safe NumPy reference
def _skew(v):
    z = np.zeros_like(v[..., 0])
    return np.stack([
        np.stack([z, -v[..., 2], v[..., 1]], -1),
        np.stack([v[..., 2], z, -v[..., 0]], -1),
        np.stack([-v[..., 1], v[..., 0], z], -1),
    ], -2)


def _velocity_maps(design: Design, bm: MassModel, R):
    """Per leg (axis -3): J_1, J_2, J_w (..., 3, 3, 3), plus b, s, d.  Complex-safe."""
    b = np.einsum("...jk,ik->...ij", R, design.b)  # (..., 3 legs, 3)
    L = design.p + b - design.a
    d = np.sqrt(np.sum(L * L, axis=-1))
    s = L / d[..., None]
    G = -_skew(b)  # v_B = G w
    eye = np.eye(3)
    ss = s[..., :, None] * s[..., None, :]
    Ps = eye - ss
    l1 = bm.cylinder_com
    l2 = d - bm.piston_com_from_b
    J1 = (l1 / d)[..., None, None] * (Ps @ G)
    J2 = (ss + (l2 / d)[..., None, None] * Ps) @ G
    Jw = (_skew(s) @ G) / d[..., None, None]
    return J1, J2, Jw, b, s, d


def _platform_inertia(bm: MassModel, R):
    IB = np.array(bm.platform_inertia)
    return R @ IB @ np.swapaxes(R, -1, -2)


def _mass_matrix_omega(design: Design, bm: MassModel, R):
    J1, J2, Jw, *_ = _velocity_maps(design, bm, R)
    It = bm.cylinder.inertia_transverse + bm.piston.inertia_transverse
    T = lambda X: np.swapaxes(X, -1, -2)  # noqa: E731
    legs = bm.cylinder.mass * T(J1) @ J1 + bm.piston.mass * T(J2) @ J2 + It * T(Jw) @ Jw
    return _platform_inertia(bm, R) + legs.sum(axis=-3)


def _mass_matrix_q(design: Design, bm: MassModel, q):
    E = euler_rate_array(q)
    return np.swapaxes(E, -1, -2) @ _mass_matrix_omega(design, bm, rotation_array(q)) @ E


# ------------------------------------------------------------------ public API
@dataclass(frozen=True)
class DynamicsTerms:
    """The terms of Eq. 18 at a batch of states, ``M q_ddot + C q_dot + K = J_q^T tau``.

    Attributes
    ----------
    M : (..., 3, 3) kg m^2          C : (..., 3, 3) kg m^2 / s
    K : (..., 3) N m                J_q : (..., 3, 3) m / rad (``d_dot = J_q q_dot``)
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    J_q: np.ndarray


def mass_matrix(design: Design, q: npt.ArrayLike, *, bodies: MassModel | None = None) -> np.ndarray:
    """The inertia matrix ``M(q)`` of Eq. 18 in Euler-angle coordinates.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad
    bodies : MassModel, optional
        Default: :func:`mass_model` of the design.

    Returns
    -------
    M : ndarray, shape (..., 3, 3), kg m^2
        Symmetric positive definite away from pitch = +-90 deg.

    One state (``q`` of shape (3,)) takes one compiled call (``_core.single.mass_matrix_one``),
    which agrees with the batched NumPy path to rounding (``tests/test_single_state.py``).
    """
    x = angles3_or_none(q)
    if x is not None:
        pk = _dynamics_pack(design, bodies)
        if pk is not None:
            out = np.empty((3, 3))
            if _single.mass_matrix_one(x, pk, out) == _single.OK:
                return out
    design = as_design(design)
    q = check_state(design, q, stroke=False)
    return _mass_matrix_q(design, _bodies(design, bodies), q)


def _dM_dq(design: Design, bm: MassModel, q, h=1e-30):
    """``dM/dq_i`` by complex-step differentiation, (..., 3 [i], 3, 3)."""
    out = []
    for i in range(3):
        qc = q.astype(complex)
        qc[..., i] += 1j * h
        out.append(_mass_matrix_q(design, bm, qc).imag / h)
    return np.stack(out, axis=-3)


def coriolis_matrix(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, *,
                    bodies: MassModel | None = None) -> np.ndarray:
    """Coriolis matrix ``C(q, q_dot)`` of Eq. 18 from the Christoffel symbols of ``M``.

    ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) q_dot_i``, so that
    ``M_dot - 2 C`` is skew-symmetric.

    Parameters
    ----------
    q, qd : array_like, shape (..., 3), rad and rad/s

    Returns
    -------
    C : ndarray, shape (..., 3, 3), kg m^2 / s
    """
    design = as_design(design)
    q, qd = check_state(design, q, qd, stroke=False)
    dM = _dM_dq(design, _bodies(design, bodies), q)  # [..., i, k, j] = dM_kj / dq_i
    term1 = np.einsum("...ikj,...i->...kj", dM, qd)
    term2 = np.einsum("...jki,...i->...kj", dM, qd)  # dM_ki/dq_j
    term3 = np.einsum("...kij,...i->...kj", dM, qd)  # dM_ij/dq_k
    return 0.5 * (term1 + term2 - term3)


def omega_dynamics(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, *,
                   bodies: MassModel | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M_w``, ``h_w`` and ``J`` with ``M_w w_dot + h_w = J^T tau`` (angular-velocity form).

    Returns ``(M_w (..., 3, 3), h_w (..., 3), J (..., 3, 3))``; ``h_w`` holds the
    velocity and gravity terms (N m).
    """
    design = as_design(design)
    q, qd = check_state(design, q, qd, stroke=False)
    bm = _bodies(design, bodies)
    shp = q.shape[:-1]
    qf, qdf = (np.ascontiguousarray(x.reshape(-1, 3)) for x in (q, qd))
    n = qf.shape[0]
    M, h, J = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3))
    plant = plant_record(design, bm, limits=False)
    _kd.omega_terms_batch(plant.geo, plant.bodies, qf, qdf, M, h, J)
    return M.reshape(shp + (3, 3)), h.reshape(shp + (3,)), J.reshape(shp + (3, 3))


def euler_lagrange(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, *,
                   bodies: MassModel | None = None) -> DynamicsTerms:
    """All terms of Eq. 18, ``M(q) q_ddot + C(q, q_dot) q_dot + K(q) = J_q^T tau``.

    Parameters
    ----------
    q, qd : array_like, shape (..., 3), rad and rad/s

    Returns
    -------
    DynamicsTerms
    """
    design = as_design(design)
    q, qd = check_state(design, q, qd, stroke=False)
    bm = _bodies(design, bodies)
    E = euler_rate_array(q)
    Et = np.swapaxes(E, -1, -2)
    _, h0, J = omega_dynamics(design, q, np.zeros_like(q), bodies=bm)
    K = np.einsum("...ij,...j->...i", Et, h0)
    return DynamicsTerms(M=_mass_matrix_q(design, bm, q), C=coriolis_matrix(design, q, qd, bodies=bm), K=K,
                         J_q=J @ E)


def gravity_vector(design: Design, q: npt.ArrayLike, *, bodies: MassModel | None = None) -> np.ndarray:
    """The gravity term ``K(q)`` of Eq. 18, ``(..., 3)`` N m (``= dV/dq``)."""
    design = as_design(design)
    q = check_state(design, q, stroke=False)
    _, h0, _ = omega_dynamics(design, q, np.zeros_like(q), bodies=bodies)
    return np.einsum("...ji,...j->...i", euler_rate_array(q), h0)


@dataclass(frozen=True)
class LegWrenches:
    """Inverse dynamics by virtual work, term by term (Eq. 10-14), all in the base frame.

    Attributes
    ----------
    tau : (..., 3) N
        Actuator forces, positive extending (Eq. 11).
    platform : (..., 3) N m
        Platform wrench ``F_p = -(I_A w_dot + w x I_A w) + (R c_P) x m_P g`` (Eq. 12).
    cylinder_force, piston_force : (..., 3 legs, 3) N
        Force parts of the cylinder and piston wrenches, ``m g - m a`` (Eq. 13-14).
    leg_torque : (..., 3 legs, 3) N m
        Moment parts of the cylinder + piston wrenches, ``-I_t alpha`` (Eq. 13-14).
    generalized : (..., 3) N m
        ``-(F_p + sum_i J_1i^T F_1i + J_2i^T F_2i + J_wi^T N_i)``, which equals ``J^T tau`` (Eq. 9).
    """

    tau: np.ndarray
    platform: np.ndarray
    cylinder_force: np.ndarray
    piston_force: np.ndarray
    leg_torque: np.ndarray
    generalized: np.ndarray


def inverse_dynamics_wrenches(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, qdd: npt.ArrayLike, *,
                              bodies: MassModel | None = None,
                              check_stroke: bool = True) -> LegWrenches:
    """Leg forces for a platform trajectory by the principle of virtual work (Eq. 6-14).

    Eq. 6, ``dq^T tau + dx_p^T F_p + sum dx_i^T F_i = 0`` for every virtual
    displacement, with ``dq = J dx_p`` (Eq. 7) and each body's virtual motion
    written through its own velocity map (Eq. 8: the legs' motion follows the
    platform's) gives ``J^T tau + F_p + sum J_i^T F_i = 0`` (Eq. 9) and
    ``tau = -J^{-T} (F_p + sum_i J_1i^T F_1i + J_2i^T F_2i)`` (Eq. 10-11).

    Parameters
    ----------
    design : Design
    q, qd, qdd : array_like, shape (..., 3)
        Euler angles (rad), rates (rad/s) and accelerations (rad/s^2); e.g. a
        time series (n_steps, 3).
    bodies : MassModel, optional
    check_stroke : bool
        Raise if a leg leaves the stroke.

    Returns
    -------
    LegWrenches

    Raises
    ------
    SingularPoseError
        The leg Jacobian is singular (no finite forces hold the platform) or the
        Euler angles are at gimbal lock.
    UnreachableError
        A leg outside the stroke.
    """
    design = as_design(design)
    q, qd, qdd = check_state(design, q, qd, stroke=flag("check_stroke", check_stroke), qdd=qdd)
    bm = _bodies(design, bodies)
    R = rotation_array(q)
    E = euler_rate_array(q)
    w = np.einsum("...ij,...j->...i", E, qd)
    Ed = euler_rate_matrix_dot(q, qd)
    wd = np.einsum("...ij,...j->...i", E, qdd) + np.einsum("...ij,...j->...i", Ed, qd)
    J1, J2, Jw, b, s, d = _velocity_maps(design, bm, R)
    g = np.array(bm.gravity)
    # leg accelerations
    vB = np.cross(w[..., None, :], b)
    aB = np.cross(wd[..., None, :], b) + np.cross(w[..., None, :], vB)
    dd = np.sum(s * vB, -1)
    sd = (vB - dd[..., None] * s) / d[..., None]
    ddd = np.sum(s * aB, -1) + (np.sum(vB * vB, -1) - dd**2) / d
    sdd = (aB - ddd[..., None] * s - 2.0 * dd[..., None] * sd) / d[..., None]
    alpha = np.cross(s, sdd)
    l1 = bm.cylinder_com
    l2 = d - bm.piston_com_from_b
    a1 = l1 * sdd
    a2 = ddd[..., None] * s + 2.0 * dd[..., None] * sd + l2[..., None] * sdd
    F1 = bm.cylinder.mass * (g - a1)  # applied wrenches (Eq. 13-14): m g - m a
    F2 = bm.piston.mass * (g - a2)
    It = bm.cylinder.inertia_transverse + bm.piston.inertia_transverse
    N = -It * alpha
    IA = _platform_inertia(bm, R)
    Iw = np.einsum("...ij,...j->...i", IA, w)
    rc = np.einsum("...ij,j->...i", R, np.array(bm.platform_com))
    Fp = -(np.einsum("...ij,...j->...i", IA, wd) + np.cross(w, Iw)) + np.cross(rc, bm.platform_mass * g)  # Eq. 12
    T = lambda X: np.swapaxes(X, -1, -2)  # noqa: E731
    legs = (T(J1) @ F1[..., None] + T(J2) @ F2[..., None] + T(Jw) @ N[..., None])[..., 0].sum(-2)
    gen = -(Fp + legs)  # = J^T tau (Eq. 9)
    J = np.cross(b, s)
    sv = np.linalg.svd(J, compute_uv=False)
    if np.any(sv[..., -1] <= JACOBIAN_SINGULAR * sv[..., 0]):
        k = np.argwhere(sv[..., -1] <= JACOBIAN_SINGULAR * sv[..., 0])[0]
        raise SingularPoseError(
            f"q{list(k) if k.size else ''}: the leg Jacobian is singular (inverse condition "
            f"{float((sv[..., -1] / sv[..., 0])[tuple(k)]):.2e}); no finite leg forces produce this motion"
        )
    tau = np.linalg.solve(T(J), gen[..., None])[..., 0]  # Eq. 10: tau = -J^{-T}(F_p + sum J_i^T F_i)
    return LegWrenches(tau=tau, platform=Fp, cylinder_force=F1, piston_force=F2, leg_torque=N, generalized=gen)


def inverse_dynamics(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, qdd: npt.ArrayLike, *,
                     bodies: MassModel | None = None) -> np.ndarray:
    """Leg forces that produce the motion ``(q, qd, qdd)`` (virtual work, Eq. 6-14).

    Parameters
    ----------
    design : Design
    q, qd, qdd : array_like, shape (..., 3), rad, rad/s, rad/s^2

    Returns
    -------
    tau : ndarray, shape (..., 3), N, positive extending.

    See :func:`inverse_dynamics_wrenches` for the terms and the errors raised.  One state (each of
    ``q``, ``qd``, ``qdd`` of shape (3,)) takes one compiled call
    (``_core.single.inverse_dynamics_one``: ``J^T tau = M_w w_dot + h_w``), which agrees with the
    batched NumPy path to rounding amplified by the Jacobian's condition (``tests/test_single_state.py``).
    """
    x, v, a = angles3_or_none(q), vec3_or_none(qd), vec3_or_none(qdd)
    if x is not None and v is not None and a is not None:
        pk = _dynamics_pack(design, bodies)
        if pk is not None:
            out = np.empty(3)
            if _single.inverse_dynamics_one(x, v, a, pk, True, out) == _single.OK:
                return out
    return inverse_dynamics_wrenches(design, q, qd, qdd, bodies=bodies).tau


def forward_dynamics(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, tau: npt.ArrayLike, *,
                     bodies: MassModel | None = None,
                     limits: bool = False) -> np.ndarray:
    """Euler-angle accelerations of the full model under leg forces ``tau``.

    Solves ``M_w w_dot = J^T tau - h_w`` and ``q_ddot = E^-1 (w_dot - E_dot q_dot)``,
    i.e. Eq. 18 for ``q_ddot``; consistent with :func:`inverse_dynamics` to rounding.

    Parameters
    ----------
    design : Design
    q, qd, tau : array_like, shape (..., 3)
        Euler angles (rad), rates (rad/s), leg forces (N, positive extending).
    bodies : MassModel, optional
    limits : bool
        Apply the actuator force-speed envelope (``design.max_force``, ``max_speed``).

    Returns
    -------
    qdd : ndarray, shape (..., 3), rad/s^2

    Raises
    ------
    ValueError, SingularPoseError (gimbal lock), UnreachableError (outside the stroke)

    One state (each of ``q``, ``qd``, ``tau`` of shape (3,)) takes one compiled call
    (``_core.single.forward_dynamics_one``), bit-identical to the batched path.
    """
    if limits is False or limits is True:
        x, v, t = angles3_or_none(q), vec3_or_none(qd), vec3_or_none(tau)
        if x is not None and v is not None and t is not None:
            pk = _dynamics_pack(design, bodies)
            if pk is not None:
                out = np.empty(3)
                if _single.forward_dynamics_one(x, v, t, pk, limits, out) == _single.OK:
                    return out
    design = as_design(design)
    q, qd, tau = check_state(design, q, qd, tau=tau)
    bm = _bodies(design, bodies)
    limits = flag("limits", limits)
    shp = q.shape
    qf, qdf, tf = (np.ascontiguousarray(x.reshape(-1, 3)) for x in (q, qd, tau))
    out = np.empty_like(qf)
    _kd.accelerations_batch(plant_record(design, bm, limits=limits), qf, qdf, tf, out)
    return out.reshape(shp)


def forward_dynamics_simplified(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, tau: npt.ArrayLike, *,
                                bodies: MassModel | None = None) -> np.ndarray:
    """The paper's simplified forward dynamics (§8, Eq. 15-17): each leg one body.

    Each leg is one rigid body pivoting about A_i with transverse inertia
    ``J_i`` about A_i (cylinder and piston at the current length); its mass
    does not translate along the leg, and the Coriolis term ``2 d_dot s_dot`` of
    its angular acceleration is dropped.  The perpendicular force the leg needs,
    ``f_N = (J_i / d_i) alpha_i x s_i`` (Eq. 15), gives the moment ``M_N`` about P
    (Eq. 16), and

        w_dot = (T_1 - V_1)^{-1} (J^T tau - T_2 + V_2)                (Eq. 17)

    with ``T_1 = I_p``, ``T_2 = w x I_p w``, ``U_1i = -b_i*``, ``U_2i = w x (w x b_i)``,
    ``V_1 = sum J_i / d_i^2 b_i* s_i*^2 U_1i``, ``V_2 = sum J_i / d_i^2 b_i* s_i*^2 U_2i``
    (``x*`` the cross-product matrix).  As printed, the model has no gravity; here
    the platform's own gravity moment is added to ``J^T tau`` so that a loaded
    platform can be compared with the full model (the legs' weight stays out).

    Parameters and returns as :func:`forward_dynamics` (``qdd`` rad/s^2).
    """
    design = as_design(design)
    q, qd, tau = check_state(design, q, qd, tau=tau)
    bm = _bodies(design, bodies)
    R, b, _, d, s = leg_geometry(design, q)
    E = euler_rate_array(q)
    w = np.einsum("...ij,...j->...i", E, qd)
    l2 = d - bm.piston_com_from_b
    Ji = (bm.cylinder.inertia_transverse + bm.cylinder.mass * bm.cylinder_com**2
          + bm.piston.inertia_transverse + bm.piston.mass * l2**2)  # about A_i
    Bs, Ss = _skew(b), _skew(s)
    U1 = -Bs
    U2 = np.cross(w[..., None, :], np.cross(w[..., None, :], b))
    k = (Ji / d**2)[..., None, None] * (Bs @ Ss @ Ss)
    V1 = (k @ U1).sum(-3)
    V2 = (k @ U2[..., None])[..., 0].sum(-2)
    Ip = _platform_inertia(bm, R)
    T2 = np.cross(w, np.einsum("...ij,...j->...i", Ip, w))
    J = np.cross(b, s)
    g = np.array(bm.gravity)
    rc = np.einsum("...ij,j->...i", R, np.array(bm.platform_com))
    rhs = np.einsum("...ji,...j->...i", J, tau) + np.cross(rc, bm.platform_mass * g) - T2 + V2
    wd = np.linalg.solve(Ip - V1, rhs[..., None])[..., 0]
    Ed = euler_rate_matrix_dot(q, qd)
    return np.linalg.solve(E, (wd - np.einsum("...ij,...j->...i", Ed, qd))[..., None])[..., 0]


def kinetic_energy(design: Design, q: npt.ArrayLike, qd: npt.ArrayLike, *,
                   bodies: MassModel | None = None) -> np.ndarray:
    """``T = 1/2 q_dot^T M(q) q_dot``, J, ``(..., 3) -> (...)``."""
    design = as_design(design)
    q, qd = check_state(design, q, qd, stroke=False)
    M = _mass_matrix_q(design, _bodies(design, bodies), q)
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)


def potential_energy(design: Design, q: npt.ArrayLike, *, bodies: MassModel | None = None) -> np.ndarray:
    """Gravitational potential ``V = -sum m g . x_com`` (J, zero at the base origin), ``(..., 3) -> (...)``."""
    design = as_design(design)
    q = check_state(design, q, stroke=False)
    bm = _bodies(design, bodies)
    R, _, _, d, s = leg_geometry(design, q)
    g = np.array(bm.gravity)
    x1 = design.a + bm.cylinder_com * s
    x2 = design.a + (d - bm.piston_com_from_b)[..., None] * s
    xp = design.p + np.einsum("...ij,j->...i", R, np.array(bm.platform_com))
    return -(bm.platform_mass * xp @ g + bm.cylinder.mass * (x1 @ g).sum(-1) + bm.piston.mass * (x2 @ g).sum(-1))
