"""Fixed-step simulation of the full dynamics (compiled RK4) under sampled-data control.

The plant state is ``(q, q_dot)`` in Euler angles, so the closed kinematic loops
are satisfied exactly at every step (no constraint drift, no soft constraints).
Control is sampled: a command is computed at every control instant and held
(zero-order hold) for ``control_dt``, which must be a whole multiple of the
physics step ``physics_dt``.  The actuators saturate at ``design.max_force`` and
follow a linear force-speed envelope that reaches zero force at
``design.max_speed`` in the direction of motion (a DC-motor-like limit; braking
force is not limited).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import as_vectors
from ..design import Design
from ..dynamics import _kernels as dk
from ..dynamics.bodies import MassModel, mass_model
from ..dynamics.model import check_state
from ..errors import UnreachableError
from ..kinematics.inverse import ik
from . import _kernels as _sk

__all__ = ["SimResult", "simulate", "simulate_ivp", "control_substeps"]


def control_substeps(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control period; raise ``ValueError`` unless it is a whole number >= 1."""
    for name, v in (("control_dt", control_dt), ("physics_dt", physics_dt)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name}: must be a positive number of seconds, got {v!r}")
    r = control_dt / physics_dt
    n = int(round(r))
    if n < 1 or abs(r - n) > 1e-9 * max(1.0, r):
        raise ValueError(
            f"control_dt: {control_dt} s is not a whole multiple of physics_dt {physics_dt} s (ratio {r:.9g})"
        )
    return n


@dataclass(frozen=True)
class SimResult:
    """A simulated trajectory, sampled at the control rate.

    Attributes
    ----------
    t : (n + 1,) s
    q, qd : (n + 1, 3) rad, rad/s
    command : (n, 3) N
        Leg forces commanded over each control period.
    tau : (n, 3) N
        Mean applied (limited) forces over each period.
    legs : (n + 1, 3) m
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    command: np.ndarray
    tau: np.ndarray
    legs: np.ndarray


def _check_legs(design: Design, q: np.ndarray, t: float) -> None:
    d = ik(design, q)
    lo, hi = design.stroke
    if np.any(d < lo - 1e-9) or np.any(d > hi + 1e-9):
        i = int(np.argmax(np.maximum(lo - d, d - hi)))
        raise UnreachableError(
            f"simulation: leg {i + 1} reached {d[i]:.5f} m at t = {t:.4f} s, outside the stroke [{lo}, {hi}] m"
        )


def simulate(design: Design, q0, qd0, control, t_end: float, *, physics_dt: float = 1e-3,
             control_dt: float = 1e-3, bodies: MassModel | None = None, limits: bool = True,
             check_stroke: bool = True) -> SimResult:
    """Simulate the full dynamics from ``(q0, qd0)`` for ``t_end`` seconds.

    Parameters
    ----------
    design : Design
        The plant.
    q0, qd0 : array_like, shape (3,), rad and rad/s
    control : callable ``(t, q, qd) -> tau`` or array (n, 3) or None
        Leg-force command (N) at each control instant (held for ``control_dt``);
        an array gives one command per period; None applies no force.
    t_end : float, s
    physics_dt, control_dt : float, s
        ``control_dt`` must be a whole multiple of ``physics_dt``.
    bodies : MassModel, optional
        The plant's bodies (default :func:`mass_model`).
    limits : bool
        Apply the actuator force-speed envelope.
    check_stroke : bool
        Raise :class:`UnreachableError` if a leg leaves the stroke.

    Returns
    -------
    SimResult
    """
    n_sub = control_substeps(control_dt, physics_dt)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end: must be positive, got {t_end!r}")
    q0, qd0 = check_state(design, q0, qd0)
    if q0.shape != (3,):
        raise ValueError(f"q0: expected shape (3,), got {q0.shape}")
    n = int(round(t_end / control_dt))
    bm = mass_model(design) if bodies is None else bodies
    mp = bm.packed()
    if control is None:
        series = np.zeros((n, 3))
    elif callable(control):
        series = None
    else:
        series = as_vectors(control, "control")
        if series.shape != (n, 3):
            raise ValueError(f"control: expected an array of shape ({n}, 3), got {series.shape}")
    q = np.empty((n + 1, 3))
    qd = np.empty((n + 1, 3))
    cmd = np.empty((n, 3))
    tau = np.empty((n, 3))
    t = np.arange(n + 1) * control_dt
    if series is not None:  # the whole horizon in one compiled call
        legs = np.empty((n + 1, 3))
        status, k = _sk.run_series(q0, qd0, np.ascontiguousarray(series), physics_dt, n_sub, design.a, design.b,
                                   design.p, mp, design.max_force, design.max_speed, limits, design.stroke[0],
                                   design.stroke[1], check_stroke, q, qd, tau, legs)
        if status == 1:
            raise FloatingPointError(f"simulation: the state diverged at t = {t[k + 1]:.4f} s; reduce physics_dt")
        if status == 2:
            _check_legs(design, q[k + 1], t[k + 1])
        return SimResult(t=t, q=q, qd=qd, command=series.copy(), tau=tau, legs=legs)
    q[0], qd[0] = q0, qd0
    qc, vc = q0.copy(), qd0.copy()
    tm = np.empty(3)
    for k in range(n):
        u = np.asarray(control(t[k], qc.copy(), vc.copy()), dtype=np.float64)
        if u.shape != (3,) or not np.all(np.isfinite(u)):
            raise ValueError(f"control: returned {u!r} at t = {t[k]:.4f} s; expected 3 finite forces (N)")
        cmd[k] = u
        dk.rk4_zoh(qc, vc, np.ascontiguousarray(u), physics_dt, n_sub, design.a, design.b, design.p, mp,
                   design.max_force, design.max_speed, limits, tm)
        if not (np.all(np.isfinite(qc)) and np.all(np.isfinite(vc))):
            raise FloatingPointError(f"simulation: the state diverged at t = {t[k + 1]:.4f} s; reduce physics_dt")
        if check_stroke:
            _check_legs(design, qc, t[k + 1])
        q[k + 1], qd[k + 1], tau[k] = qc, vc, tm
    return SimResult(t=t, q=q, qd=qd, command=cmd, tau=tau, legs=ik(design, q))


def simulate_ivp(design: Design, q0, qd0, tau_fn, t_end: float, *, bodies: MassModel | None = None,
                 rtol: float = 1e-11, atol: float = 1e-12, t_eval=None):
    """Reference path: the same dynamics integrated by ``scipy.integrate.solve_ivp`` (DOP853).

    ``tau_fn(t, q, qd) -> (3,)`` N is evaluated continuously (no hold, no limits).
    Returns the ``solve_ivp`` solution (``y[:3]`` = q, ``y[3:]`` = qd).
    """
    from scipy.integrate import solve_ivp

    q0, qd0 = check_state(design, q0, qd0)
    bm = mass_model(design) if bodies is None else bodies
    mp = bm.packed()
    out = np.empty(3)
    ta = np.empty(3)
    W = np.empty((34, 3))

    def f(t, y):
        qv, vv = y[:3].copy(), y[3:].copy()
        u = np.asarray(tau_fn(t, qv, vv), dtype=np.float64)
        dk.qdd_full(qv, vv, u, design.a, design.b, design.p, mp, 0.0, 1.0, False, out, ta, W)
        return np.concatenate([vv, out])

    return solve_ivp(f, (0.0, t_end), np.concatenate([q0, qd0]), method="DOP853", rtol=rtol, atol=atol,
                     t_eval=t_eval)
