"""The compiled closed loop: a controller on the full-dynamics plant, over a reference trajectory."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from .._core import loop as _kl
from .._core import realism as _kr
from .._core import sim as _ks
from ..design import Design, as_design
from ..dynamics._checks import vectors
from ..dynamics.bodies import MassModel
from ..dynamics.model import plant_record
from ..kinematics.forward.result import NewtonOptions
from ..sim.integrate import control_substeps, start_state
from ..sim.realism import Realism, branch_summary, encoder_noise, loop_act
from ..sim.result import TimeResponse, from_trace
from ..tolerances import ESTIMATOR_FK_TOL, MAX_ACCEL, MAX_POSE_ANGLE, MAX_RATE, MAX_SIM_STEPS
from .controllers import Controller

__all__ = ["closed_loop", "real_closed_loop", "RealRun"]


def closed_loop(design: Design, controller: Controller, q_ref: npt.ArrayLike, qd_ref: npt.ArrayLike,
                qdd_ref: npt.ArrayLike, *, q0: npt.ArrayLike | None = None, qd0: npt.ArrayLike | None = None,
                control_dt: float = 1e-3, physics_dt: float = 1e-3, plant: MassModel | None = None,
                realism: Realism | None = None) -> TimeResponse:
    """Run ``controller`` on the full-dynamics plant along a reference, in one compiled call.

    Parameters
    ----------
    design : Design
        Geometry, limits and gravity of the plant (and of the controller).
    controller : a controller of :mod:`parawrist.control`
    q_ref, qd_ref, qdd_ref : array_like (n, 3)
        Reference angles (rad), rates (rad/s) and accelerations (rad/s^2) at the control
        instants ``t_0 .. t_n-1``; the command of period k is computed from sample k.
    q0, qd0 : (3,) rad, rad/s
        Initial state (default: the reference's first sample, at rest).
    control_dt, physics_dt : s
        Control period, a whole multiple of the RK4 physics step.
    plant : MassModel, optional
        The plant's bodies (default :func:`mass_model`): pass a perturbed model for robustness
        studies; the controller keeps its own (``ComputedTorque.model``).
    realism : Realism, optional
        Sensing and actuation realism (:mod:`parawrist.sim.realism`); None or an ideal one: the
        controller reads the true state and the plant applies the command (the ideal loop).
        Otherwise (:mod:`parawrist._core.realism`): with ``estimate`` the controller reads an
        estimator (encoder readings, ``latency_steps`` periods late, to forward kinematics by Newton
        from the filter's prediction, then an alpha-beta tracker for the rates, extrapolated over
        the latency); with friction the plant applies the command through the force lag and adds
        each leg's friction; ``compensate`` adds a friction feedforward.

    Returns
    -------
    TimeResponse
        ``n + 1`` states, ``n`` commands (``saturated``: the controller limited the command); a
        divergence or a leg out of the stroke ends it early with ``success`` False.  With a
        realism: ``tau`` the applied actuator force (after the lag), ``friction``, and with an
        estimator ``q_est``, ``qd_est``, the counts ``ambiguous_steps``, ``rejected_steps`` and the
        branch monitor's ``branch_switches``, ``branch_error_detected``.
    """
    design, n_sub, qr, qdr, qddr, qs, qds = _checked(design, controller, q_ref, qd_ref, qdd_ref, q0, qd0,
                                                     control_dt, physics_dt)
    if realism is not None and not isinstance(realism, Realism):
        raise TypeError(f"realism: expected a parawrist.sim.realism.Realism, got {type(realism).__name__}")
    law = controller.pack(design)
    trace = _ks.new_trace(qr.shape[0])
    pl = plant_record(design, plant, name="plant")
    if realism is None or realism.ideal:
        status, m = _kl.run_loop(law, pl, qr, qdr, qddr, qs, qds, float(control_dt), n_sub, trace)
        return from_trace(trace, control_dt, status, m, f"{controller.name} closed loop", design.stroke)
    return _real_loop(design, controller.name, law, pl, realism, qr, qdr, qddr, qs, qds, float(control_dt),
                      n_sub, trace)[0]


def _checked(design: Design, controller: Controller, q_ref: npt.ArrayLike, qd_ref: npt.ArrayLike,
             qdd_ref: npt.ArrayLike, q0: npt.ArrayLike | None, qd0: npt.ArrayLike | None, control_dt: float,
             physics_dt: float) -> tuple[Design, int, npt.NDArray[np.float64], npt.NDArray[np.float64],
                                         npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The checked arguments of a closed loop: ``(design, n_sub, q_ref, qd_ref, qdd_ref, q0, qd0)``."""
    design = as_design(design)
    if not isinstance(controller, Controller):
        raise TypeError(f"controller: expected a controller of parawrist.control (PID, FuzzyPD, ...), "
                        f"got {type(controller).__name__}")
    n_sub = control_substeps(control_dt, physics_dt)
    qr, qdr, qddr = (np.ascontiguousarray(vectors(x, nm, *bound)) for x, nm, bound in
                     ((q_ref, "q_ref", (MAX_POSE_ANGLE, "rad")), (qd_ref, "qd_ref", (MAX_RATE, "rad/s")),
                      (qdd_ref, "qdd_ref", (MAX_ACCEL, "rad/s^2"))))
    for x, nm in ((qr, "q_ref"), (qdr, "qd_ref"), (qddr, "qdd_ref")):
        if x.ndim != 2 or x.shape[0] < 1:
            raise ValueError(f"{nm}: expected an (n, 3) array with n >= 1, got shape {x.shape}")
    if not (qr.shape == qdr.shape == qddr.shape):
        raise ValueError(f"q_ref, qd_ref, qdd_ref: expected three (n, 3) arrays of one length, got {qr.shape}, "
                         f"{qdr.shape}, {qddr.shape}")
    n = qr.shape[0]
    if n * n_sub > MAX_SIM_STEPS:
        raise ValueError(f"q_ref: {n} periods of {n_sub} physics steps is more than {MAX_SIM_STEPS:g} steps")
    qs, qds = start_state(design, qr[0] if q0 is None else q0, np.zeros(3) if qd0 is None else qd0)
    return design, n_sub, qr, qdr, qddr, qs, qds


def _real_loop(design: Design, name: str, law, pl, realism: Realism, q_ref, qd_ref, qdd_ref, q0, qd0,
               control_dt: float, n_sub: int, trace, *, qe0=None, monitor: bool = True):
    """The compiled loop of a real device (:func:`parawrist._core.realism.run_real_loop`; from the estimate
    ``qe0`` (3,) rad, at rest, with :func:`~parawrist._core.realism.run_real_loop_from`): its result and the
    loop's own trace (:class:`~parawrist._core.realism.RealTrace`) and the periods run."""
    n = q_ref.shape[0]
    friction = realism.coulomb > 0 or realism.viscous > 0
    act = loop_act(realism, control_dt, monitor=monitor)
    noise = encoder_noise(realism, n)
    ext = _kr.new_real_trace(n)
    model = plant_record(design, None, name="plant")
    opt = NewtonOptions(tol=ESTIMATOR_FK_TOL).packed
    if qe0 is None:
        status, m = _kr.run_real_loop(law, pl, model, act, design.packed_geometry, opt, q_ref, qd_ref,
                                      qdd_ref, q0, qd0, control_dt, n_sub, noise, trace, ext)
    else:
        status, m = _kr.run_real_loop_from(law, pl, model, act, design.packed_geometry, opt, q_ref, qd_ref,
                                           qdd_ref, q0, qd0, qe0, control_dt, n_sub, noise, trace, ext)
    res = from_trace(trace, control_dt, status, m, f"{name} closed loop", design.stroke)
    flags = ext.flags[:m]
    switches, detected, _ = branch_summary(flags, control_dt)
    est = realism.estimate
    return replace(res, q_est=ext.q_est[:m] if est else None, qd_est=ext.qd_est[:m] if est else None,
                   readings=ext.readings[:m] if est else None,
                   friction=ext.friction[:m] if friction else None,
                   ambiguous_steps=int(np.count_nonzero(flags & _kr.AMBIGUOUS)),
                   rejected_steps=int(np.count_nonzero(flags & _kr.REJECTED)),
                   branch_switches=switches, branch_error_detected=detected), ext, m


class RealRun(NamedTuple):
    """A realistic closed loop (:func:`real_closed_loop`): the :class:`~parawrist.sim.result.TimeResponse`
    (``response``), the estimator's ``flags`` and the branch monitor's ``branch_evidence`` per period
    (:class:`parawrist._core.realism.RealTrace`), and the branch report of
    :func:`~parawrist.sim.realism.branch_summary`: ``branch_switches`` (int), ``branch_error_detected``
    (bool), ``first_branch_error_s`` (s or None)."""

    response: TimeResponse
    flags: npt.NDArray[np.int8]
    branch_evidence: npt.NDArray[np.float64]
    branch_switches: int
    branch_error_detected: bool
    first_branch_error_s: float | None


def real_closed_loop(design: Design, controller: Controller, q_ref: npt.ArrayLike, qd_ref: npt.ArrayLike,
                     qdd_ref: npt.ArrayLike, realism: Realism, *, q0: npt.ArrayLike | None = None,
                     qd0: npt.ArrayLike | None = None, q0_estimate: npt.ArrayLike | None = None,
                     control_dt: float = 1e-3, physics_dt: float = 1e-3, plant: MassModel | None = None,
                     monitor: bool = True) -> RealRun:
    """:func:`closed_loop` with a realism, reporting the estimator's branch.

    The same run, bit for bit, as ``closed_loop(..., realism=realism)`` (``response``), plus the
    per-period flags and the branch report.  ``realism`` must not be ideal (the ideal loop has no
    estimator).  ``q0_estimate`` (3,) rad: the estimator's initial orientation (at rest), default the
    plant's ``q0`` -- another assembly mode of the same legs starts the estimate on the wrong branch.
    ``monitor`` False runs without the branch monitor (to measure what it does).
    """
    design, n_sub, qr, qdr, qddr, qs, qds = _checked(design, controller, q_ref, qd_ref, qdd_ref, q0, qd0,
                                                     control_dt, physics_dt)
    if not isinstance(realism, Realism):
        raise TypeError(f"realism: expected a parawrist.sim.realism.Realism, got {type(realism).__name__}")
    if realism.ideal or not realism.estimate:
        raise ValueError("realism: real_closed_loop needs an estimator (estimate=True); an ideal realism is "
                         "closed_loop's ideal loop")
    qe0 = qs.copy() if q0_estimate is None else start_state(design, q0_estimate, np.zeros(3))[0]
    trace = _ks.new_trace(qr.shape[0])
    res, ext, m = _real_loop(design, controller.name, controller.pack(design),
                             plant_record(design, plant, name="plant"), realism, qr, qdr, qddr, qs, qds,
                             float(control_dt), n_sub, trace, qe0=qe0, monitor=monitor)
    return RealRun(res, ext.flags[:m], ext.branch_evidence[:m], *branch_summary(ext.flags[:m], control_dt))
