"""The one time-response result of the simulators (open loop and closed loop)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from .._core import sim as _ks

__all__ = ["TimeResponse"]


@dataclass(frozen=True)
class TimeResponse:
    """A simulated trajectory sampled at the control instants ``t_k = k control_dt`` (SI units).

    Sample convention: states at the ``n + 1`` instants ``t_0 .. t_n`` (the initial state first,
    the state after the last period last), inputs per control period ``[t_k, t_k+1)``, ``n`` of them.
    If the run fails (``success`` False) the arrays end at the state where the failure was
    detected: after ``n_periods`` completed periods, states ``t_0 .. t_m`` (``m = n_periods``) and the
    inputs of the ``m`` completed periods.  A failure (divergence, a leg leaving the stroke) is
    reported here, never raised; invalid arguments still raise ``ValueError``.

    Attributes
    ----------
    t : (m + 1,) s
    q, qd : (m + 1, 3) rad, rad/s
        Euler angles and their rates.
    legs : (m + 1, 3) m
        Leg lengths of each state.
    command : (m, 3) N
        The leg forces commanded for each period (held by the plant).
    tau : (m, 3) N
        Mean applied (limited) force over each period.
    saturated : (m,) bool
        The command of the period was limited: by the controller's saturation or speed guard
        (closed loop), by the actuator envelope (an open-loop command).
    success : bool
    message : str
        ``"ok"`` or what failed, and when.
    q_est, qd_est : (m, 3) rad, rad/s, or None
        The state the controller saw in each period (a closed loop with an estimator,
        :class:`parawrist.sim.realism.Realism`): the estimate from the encoders, extrapolated over
        the latency; None when the controller read the true state.
    readings : (m, 3) m, or None
        The encoder reading the estimator got in each period (after the latency); None without one.
    friction : (m, 3) N, or None
        Mean friction force of each leg over each period (positive extending; None without friction).
    ambiguous_steps, rejected_steps : int
        Estimator periods whose forward kinematics was ambiguous (another assembly mode within
        reach: the branch was chosen by the prediction) and whose solution was rejected (not
        converged or a jump; the estimate coasted); 0 without an estimator.
    branch_switches : int
        Periods at which the estimator's branch monitor switched the estimate to the other
        assembly mode (:func:`parawrist._core.realism.branch_monitor`); 0 without an estimator.
    branch_error_detected : bool
        The branch monitor found the estimate on the wrong assembly mode at least once.
    """

    t: npt.NDArray[np.float64]
    q: npt.NDArray[np.float64]
    qd: npt.NDArray[np.float64]
    legs: npt.NDArray[np.float64]
    command: npt.NDArray[np.float64]
    tau: npt.NDArray[np.float64]
    saturated: npt.NDArray[np.bool_]
    success: bool
    message: str
    q_est: npt.NDArray[np.float64] | None = None
    qd_est: npt.NDArray[np.float64] | None = None
    readings: npt.NDArray[np.float64] | None = None
    friction: npt.NDArray[np.float64] | None = None
    ambiguous_steps: int = 0
    rejected_steps: int = 0
    branch_switches: int = 0
    branch_error_detected: bool = False

    @property
    def n_periods(self) -> int:
        """Completed control periods (``len(command)``)."""
        return int(self.command.shape[0])


_FAILURES = {_ks.DIVERGED: "the state diverged", _ks.LEFT_STROKE: "a leg left its stroke"}


def from_trace(trace: _ks.Trace, control_dt: float, status: int, m: int, what: str,
               stroke: tuple[float, float]) -> TimeResponse:
    """The :class:`TimeResponse` of a kernel run ``(status, m)``; ``what`` names the run in the
    failure message, ``stroke`` (m) is the design's."""
    t = cast("npt.NDArray[np.float64]", np.arange(m + 1) * control_dt)  # int64 array * float is float64
    if status == _ks.OK:
        message = "ok"
    else:
        message = f"{what}: {_FAILURES[status]} at t = {t[-1]:.4f} s"
        if status == _ks.LEFT_STROKE:
            lo, hi = stroke
            i = int(np.argmax(np.maximum(lo - trace.legs[m], trace.legs[m] - hi)))
            message += f" (leg {i + 1} at {trace.legs[m, i]:.5f} m, outside [{lo}, {hi}] m)"
    return TimeResponse(t=t, q=trace.q[:m + 1], qd=trace.qd[:m + 1], legs=trace.legs[:m + 1],
                        command=trace.command[:m], tau=trace.tau[:m], saturated=trace.saturated[:m],
                        success=status == _ks.OK, message=message)
