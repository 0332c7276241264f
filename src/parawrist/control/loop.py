"""The compiled closed loop: a controller on the full-dynamics plant, over a reference trajectory."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_vectors
from ..design import Design
from ..dynamics.bodies import MassModel, mass_model
from ..dynamics.model import check_state
from ..sim.integrate import control_substeps
from . import _kernels as ck

__all__ = ["ClosedLoopResult", "closed_loop"]


@dataclass(frozen=True)
class ClosedLoopResult:
    """Samples at the control instants (SI units).

    q, qd (n, 3) rad, rad/s ; cmd (n, 3) N held over each period ; tau (n, 3) N mean applied ;
    legs (n, 3) m ; saturated (n,) ; status 0 ok, 1 diverged, 2 a leg left the stroke ;
    n_valid : samples before a failure (n when status is 0) ; message : str
    """

    q: np.ndarray
    qd: np.ndarray
    cmd: np.ndarray
    tau: np.ndarray
    legs: np.ndarray
    saturated: np.ndarray
    status: int
    n_valid: int
    message: str


def closed_loop(design: Design, controller, q_ref, qd_ref, qdd_ref, *, q0=None, qd0=None, control_dt: float = 1e-3,
                physics_dt: float = 1e-3, plant: MassModel | None = None) -> ClosedLoopResult:
    """Run ``controller`` on the full-dynamics plant along a reference, in one compiled call.

    Parameters
    ----------
    design : Design
        Geometry, limits and gravity of the plant (and of the controller).
    controller : a controller of :mod:`parawrist.control`
    q_ref, qd_ref, qdd_ref : array_like (n, 3)
        Reference angles (rad), rates (rad/s) and accelerations (rad/s^2) at the control instants.
    q0, qd0 : (3,) rad, rad/s
        Initial state (default: the reference's first sample, at rest).
    control_dt, physics_dt : s
        Control period, a whole multiple of the RK4 physics step.
    plant : MassModel, optional
        The plant's bodies (default :func:`mass_model`): pass a perturbed model for robustness
        studies; the controller keeps its own (``ComputedTorque.model``).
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
    kind, prm, fis, mp_model = controller.pack(design)
    plant = mass_model(design) if plant is None else plant
    n = q_ref.shape[0]
    q, qd, cmd, tau, legs = (np.zeros((n, 3)) for _ in range(5))
    sat = np.zeros(n, dtype=np.bool_)
    status, k = ck.run_loop(kind, prm, fis, mp_model, plant.packed(), design.a, design.b, design.p, q_ref, qd_ref,
                            qdd_ref, np.ascontiguousarray(q0), np.ascontiguousarray(qd0), float(control_dt), n_sub,
                            controller.damping, design.max_force, design.max_speed, design.stroke[0],
                            design.stroke[1], q, qd, cmd, tau, legs, sat)
    msg = {0: "ok", 1: "the closed loop diverged", 2: "the closed loop drove a leg out of its stroke"}[int(status)]
    if status:
        msg += f" at t = {k * control_dt:.3f} s"
    return ClosedLoopResult(q, qd, cmd, tau, legs, sat, int(status), int(k), msg)
