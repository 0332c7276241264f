"""The compiled closed loop: a controller on the full-dynamics plant, over a reference trajectory."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .._core import loop as _kl
from .._core import sim as _ks
from .._validate import as_vectors
from ..design import Design
from ..dynamics.bodies import MassModel
from ..dynamics.model import check_state, plant_record
from ..sim.integrate import control_substeps
from ..sim.result import TimeResponse, from_trace
from .controllers import Controller

__all__ = ["closed_loop"]


def closed_loop(design: Design, controller: Controller, q_ref: npt.ArrayLike, qd_ref: npt.ArrayLike,
                qdd_ref: npt.ArrayLike, *, q0: npt.ArrayLike | None = None, qd0: npt.ArrayLike | None = None,
                control_dt: float = 1e-3, physics_dt: float = 1e-3, plant: MassModel | None = None) -> TimeResponse:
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

    Returns
    -------
    TimeResponse
        ``n + 1`` states, ``n`` commands (``saturated``: the controller limited the command); a
        divergence or a leg out of the stroke ends it early with ``success`` False.
    """
    n_sub = control_substeps(control_dt, physics_dt)
    q_ref, qd_ref, qdd_ref = (np.ascontiguousarray(as_vectors(x, nm)) for x, nm in
                              ((q_ref, "q_ref"), (qd_ref, "qd_ref"), (qdd_ref, "qdd_ref")))
    if q_ref.ndim != 2 or not (q_ref.shape == qd_ref.shape == qdd_ref.shape):
        raise ValueError(f"q_ref, qd_ref, qdd_ref: expected three (n, 3) arrays, got {q_ref.shape}, "
                         f"{qd_ref.shape}, {qdd_ref.shape}")
    q0 = q_ref[0] if q0 is None else q0
    qd0 = np.zeros(3) if qd0 is None else qd0
    q0, qd0 = check_state(design, q0, qd0)
    law = controller.pack(design)
    n = q_ref.shape[0]
    trace = _ks.new_trace(n)
    status, m = _kl.run_loop(law, plant_record(design, plant), q_ref, qd_ref, qdd_ref,
                             np.array(q0, dtype=np.float64), np.array(qd0, dtype=np.float64), float(control_dt),
                             n_sub, trace)
    return from_trace(trace, control_dt, status, m, f"{controller.name} closed loop", design.stroke)
