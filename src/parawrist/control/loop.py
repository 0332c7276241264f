"""The compiled closed loop: a controller on the full-dynamics plant, over a reference trajectory."""

from __future__ import annotations

from dataclasses import replace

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

__all__ = ["closed_loop"]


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
    design = as_design(design)
    if not isinstance(controller, Controller):
        raise TypeError(f"controller: expected a controller of parawrist.control (PID, FuzzyPD, ...), "
                        f"got {type(controller).__name__}")
    n_sub = control_substeps(control_dt, physics_dt)
    q_ref, qd_ref, qdd_ref = (np.ascontiguousarray(vectors(x, nm, *bound)) for x, nm, bound in
                              ((q_ref, "q_ref", (MAX_POSE_ANGLE, "rad")), (qd_ref, "qd_ref", (MAX_RATE, "rad/s")),
                               (qdd_ref, "qdd_ref", (MAX_ACCEL, "rad/s^2"))))
    for x, nm in ((q_ref, "q_ref"), (qd_ref, "qd_ref"), (qdd_ref, "qdd_ref")):
        if x.ndim != 2 or x.shape[0] < 1:
            raise ValueError(f"{nm}: expected an (n, 3) array with n >= 1, got shape {x.shape}")
    if not (q_ref.shape == qd_ref.shape == qdd_ref.shape):
        raise ValueError(f"q_ref, qd_ref, qdd_ref: expected three (n, 3) arrays of one length, got {q_ref.shape}, "
                         f"{qd_ref.shape}, {qdd_ref.shape}")
    n = q_ref.shape[0]
    if n * n_sub > MAX_SIM_STEPS:
        raise ValueError(f"q_ref: {n} periods of {n_sub} physics steps is more than {MAX_SIM_STEPS:g} steps")
    q0 = q_ref[0] if q0 is None else q0
    qd0 = np.zeros(3) if qd0 is None else qd0
    q0, qd0 = start_state(design, q0, qd0)
    if realism is not None and not isinstance(realism, Realism):
        raise TypeError(f"realism: expected a parawrist.sim.realism.Realism, got {type(realism).__name__}")
    law = controller.pack(design)
    trace = _ks.new_trace(n)
    pl = plant_record(design, plant, name="plant")
    if realism is None or realism.ideal:
        status, m = _kl.run_loop(law, pl, q_ref, qd_ref, qdd_ref, q0, qd0, float(control_dt), n_sub, trace)
        return from_trace(trace, control_dt, status, m, f"{controller.name} closed loop", design.stroke)
    return _real_loop(design, controller.name, law, pl, realism, q_ref, qd_ref, qdd_ref, q0, qd0, float(control_dt),
                      n_sub, trace)


def _real_loop(design: Design, name: str, law, pl, realism: Realism, q_ref, qd_ref, qdd_ref, q0, qd0,
               control_dt: float, n_sub: int, trace) -> TimeResponse:
    """The compiled loop of a real device (:func:`parawrist._core.realism.run_real_loop`) and its result."""
    n = q_ref.shape[0]
    friction = realism.coulomb > 0 or realism.viscous > 0
    act = loop_act(realism, control_dt)
    noise = encoder_noise(realism, n)
    ext = _kr.new_real_trace(n)
    status, m = _kr.run_real_loop(law, pl, plant_record(design, None, name="plant"), act, design.packed_geometry, NewtonOptions(tol=ESTIMATOR_FK_TOL).packed, q_ref, qd_ref,
                                  qdd_ref, q0, qd0, control_dt, n_sub, noise, trace, ext)
    res = from_trace(trace, control_dt, status, m, f"{name} closed loop", design.stroke)
    flags = ext.flags[:m]
    switches, detected, _ = branch_summary(flags, control_dt)
    est = realism.estimate
    return replace(res, q_est=ext.q_est[:m] if est else None, qd_est=ext.qd_est[:m] if est else None,
                   readings=ext.readings[:m] if est else None,
                   friction=ext.friction[:m] if friction else None,
                   ambiguous_steps=int(np.count_nonzero(flags & _kr.AMBIGUOUS)),
                   rejected_steps=int(np.count_nonzero(flags & _kr.REJECTED)),
                   branch_switches=switches, branch_error_detected=detected)
