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
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from .._core import sim as _ks
from .._core.dynamics import accelerations, new_dyn_work
from .._validate import flag
from ..design import Design, as_design
from ..dynamics._checks import number, vectors
from ..dynamics.bodies import MassModel
from ..dynamics.model import check_state, plant_record
from ..tolerances import (
    IVP_MAX_TOL,
    IVP_MIN_ATOL,
    IVP_MIN_RTOL,
    MAX_LEG_FORCE,
    MAX_RATE,
    MAX_SIM_STEPS,
    MAX_SIM_TIME,
    SUBSTEP_RATIO_TOL,
)
from .result import TimeResponse, from_trace

__all__ = ["simulate", "simulate_ivp", "control_substeps"]

#: A state-feedback command: ``(t s, q (3,) rad, qd (3,) rad/s) -> tau (3,) N``.
Control = Callable[[float, np.ndarray, np.ndarray], npt.ArrayLike]


def control_substeps(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control period; raise ``ValueError`` unless it is a whole number >= 1."""
    for name, v in (("control_dt", control_dt), ("physics_dt", physics_dt)):
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= MAX_SIM_TIME):
            raise ValueError(f"{name}: must be a positive number of seconds <= {MAX_SIM_TIME:g}, got {v!r}")
    r = control_dt / physics_dt
    if r > MAX_SIM_STEPS:
        raise ValueError(f"physics_dt: {physics_dt} s gives {r:.3g} physics steps per control period "
                         f"(control_dt {control_dt} s), more than {MAX_SIM_STEPS:g}")
    n = int(round(r))
    if n < 1 or abs(r - n) > SUBSTEP_RATIO_TOL * max(1.0, r):
        raise ValueError(
            f"control_dt: {control_dt} s is not a whole multiple of physics_dt {physics_dt} s (ratio {r:.9g})"
        )
    return n


class _Diverged(Exception):
    """The state left the range the dynamics is defined on (inside :func:`simulate_ivp`)."""


def _command(u: Any, name: str, t: float) -> np.ndarray:
    """A control callable's result as 3 finite forces (N) within MAX_LEG_FORCE; else ``ValueError``."""
    try:
        a = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.abs(a) <= MAX_LEG_FORCE):
        raise ValueError(f"{name}: returned {u!r} at t = {t:.4f} s; expected 3 finite forces within "
                         f"{MAX_LEG_FORCE:g} N")
    return a


def periods(t_end: float, control_dt: float, n_sub: int) -> int:
    """Control periods of a run, ``round(t_end / control_dt)``, bounded by MAX_SIM_STEPS physics steps."""
    n = int(round(t_end / control_dt))
    if n * n_sub > MAX_SIM_STEPS:
        raise ValueError(f"t_end: {t_end:g} s at physics_dt {control_dt / n_sub:g} s is {n * n_sub:g} physics steps, "
                         f"more than {MAX_SIM_STEPS:g}")
    return n


def start_state(design: Design, q0: npt.ArrayLike, qd0: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """A simulator's initial state: one (3,) state within the stroke, as fresh float64 arrays."""
    q0, qd0 = check_state(design, q0, qd0, names=("q0", "qd0"))
    if q0.shape != (3,):
        raise ValueError(f"q0, qd0: expected one state of shape (3,), got {q0.shape}")
    return np.array(q0, dtype=np.float64), np.array(qd0, dtype=np.float64)


def simulate(design: Design, q0: npt.ArrayLike, qd0: npt.ArrayLike, control: Control | npt.ArrayLike | None,
             t_end: float, *, physics_dt: float = 1e-3, control_dt: float = 1e-3, bodies: MassModel | None = None,
             limits: bool = True, check_stroke: bool = True) -> TimeResponse:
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
        ``n = round(t_end / control_dt)`` control periods.
    physics_dt, control_dt : float, s
        ``control_dt`` must be a whole multiple of ``physics_dt``.
    bodies : MassModel, optional
        The plant's bodies (default :func:`mass_model`).
    limits : bool
        Apply the actuator force-speed envelope.
    check_stroke : bool
        End the run (``success`` False) if a leg leaves the stroke.

    Returns
    -------
    TimeResponse
        ``n + 1`` states, ``n`` commands; a divergence or a leg out of the stroke ends it early
        with ``success`` False and the reason in ``message``.

    Raises
    ------
    ValueError
        Invalid arguments, or a ``control`` callable returning anything but 3 finite forces.
    """
    design = as_design(design)
    n_sub = control_substeps(control_dt, physics_dt)
    t_end = number("t_end", t_end, positive=True, hi=MAX_SIM_TIME, unit="s")
    n = periods(t_end, control_dt, n_sub)
    q0, qd0 = start_state(design, q0, qd0)
    plant = plant_record(design, bodies, limits=flag("limits", limits))
    check_stroke = flag("check_stroke", check_stroke)
    trace = _ks.new_trace(n)
    if control is None or not callable(control):
        if control is not None:
            series = vectors(control, "control", MAX_LEG_FORCE, "N")
            if series.shape != (n, 3):
                raise ValueError(f"control: expected an array of shape ({n}, 3), got {series.shape}")
            trace.command[:] = series
        # the whole horizon in one compiled call
        status, m = _ks.run_series(plant, q0, qd0, physics_dt, n_sub, check_stroke, trace)
        return from_trace(trace, control_dt, status, m, "simulation", design.stroke)
    qc, vc = q0.copy(), qd0.copy()
    _ks.record_state(plant, qc, vc, 0, False, trace)
    status, m = _ks.OK, n
    for k in range(n):
        tk = k * control_dt
        u = _command(control(tk, qc.copy(), vc.copy()), "control", tk)
        trace.command[k] = u
        status = _ks.advance(plant, qc, vc, k, physics_dt, n_sub, check_stroke, trace)
        if status != _ks.OK:
            m = k if status == _ks.DIVERGED else k + 1
            break
    return from_trace(trace, control_dt, status, m, "simulation", design.stroke)


def simulate_ivp(design: Design, q0: npt.ArrayLike, qd0: npt.ArrayLike, tau_fn: Control, t_end: float, *,
                 bodies: MassModel | None = None, rtol: float = 1e-11, atol: float = 1e-12,
                 t_eval: npt.ArrayLike | None = None) -> Any:
    """Reference path: the same dynamics integrated by ``scipy.integrate.solve_ivp`` (DOP853).

    ``tau_fn(t, q, qd) -> (3,)`` N is evaluated continuously (no hold, no limits).
    Returns the ``solve_ivp`` solution (``y[:3]`` = q, ``y[3:]`` = qd).
    """
    from scipy.integrate import solve_ivp

    design = as_design(design)
    if not callable(tau_fn):
        raise TypeError(f"tau_fn: expected a callable (t, q, qd) -> (3,) N, got {type(tau_fn).__name__}")
    t_end = number("t_end", t_end, positive=True, hi=MAX_SIM_TIME, unit="s")
    rtol = number("rtol", rtol, lo=IVP_MIN_RTOL, hi=IVP_MAX_TOL)
    atol = number("atol", atol, lo=IVP_MIN_ATOL, hi=IVP_MAX_TOL)
    if t_eval is not None:
        try:
            te = np.asarray(t_eval, dtype=np.float64)
        except (TypeError, ValueError):
            te = np.zeros((0, 0))
        if (te.ndim != 1 or np.iscomplexobj(t_eval) or not np.all(np.isfinite(te)) or np.any(te < 0.0)
                or np.any(te > t_end)):
            raise ValueError(f"t_eval: expected a 1-D array of finite times within [0, t_end = {t_end:g}] s")
        t_eval = te
    q0, qd0 = start_state(design, q0, qd0)
    plant = plant_record(design, bodies, limits=False)
    ws = new_dyn_work()
    out = np.empty(3)

    def f(t, y):
        qv, vv = y[:3].copy(), y[3:].copy()
        u = _command(tau_fn(t, qv, vv), "tau_fn", t)
        accelerations(plant, qv, vv, u, ws, out)
        if not (np.all(np.isfinite(out)) and np.abs(vv).max() <= MAX_RATE):
            raise _Diverged
        return np.concatenate([vv, out])

    try:
        return solve_ivp(f, (0.0, t_end), np.concatenate([q0, qd0]), method="DOP853", rtol=rtol, atol=atol,
                         t_eval=t_eval)
    except _Diverged:
        raise ValueError(f"qd0, tau_fn: the state diverged (rates above {MAX_RATE:g} rad/s) within "
                         f"t_end = {t_end:g} s") from None
