"""The aim reference of the sentry: predicted target motion, free roll, rate-limited slews.

Everything here depends on the target only, not on the plant, so the reference
is computed before the closed-loop simulation:

* **Target fixes**: the true position at the control instants, or noisy fixes
  at a lower rate (e.g. 0.2 m standard deviation at 25 Hz) filtered by a
  constant-velocity Kalman filter (:func:`kalman_track`), which also predicts
  the position ``lead`` seconds ahead so the aim leads instead of lags.
* **Aim angles** (§9.2): pitch and yaw point the barrel at the (predicted)
  target; roll about the barrel is free.  The paper fixes roll = 0.01 rad,
  which passes close to the singular line roll = yaw = 0 where yaw crosses 0
  (Tab. 2, point 4).  :func:`roll_schedule` instead chooses the roll along the
  path (dynamic programming over a roll grid) to keep the Jacobian well
  conditioned, with a penalty on roll rate.
* **Rate limits**: the reference is passed through a rate- and
  acceleration-limited filter (:func:`shape_reference`) so that the first slew
  (34 deg at t = 0) asks for leg speeds and forces the actuators can give.
* **The safe set** (``CONVENTIONS.md``, "Reachability and the safe set"): every sample of the
  reference, shaped ones included, is feasible with a 2 mm stroke margin.  The roll schedule picks
  among feasible rolls; per sample the target orientation takes the scheduled roll when it is
  feasible, else the nearest feasible roll (the free roll extends the reach); a line of sight out
  of reach is replaced by the nearest feasible orientation, followed along the reach boundary
  (:func:`parawrist.workspace.reach_track`) and left as soon as the target is reachable again.  The
  shaping checks each step and repairs one that would leave the safe set.  The reference records,
  per sample, whether the *true* target is reachable and its nearest-feasible error.
* **Out of reach** (the conventions' one exception): shortly before the target's predicted path
  (constant velocity from the aimed position and velocity, at most 2 s ahead: what a causal aim knows)
  re-enters the reach, no earlier than the slew there takes at the shaping's limits, the aim leaves the
  boundary to wait at the re-entry point (:func:`anticipate`, ``AimReference.anticipating``).  Along the
  boundary the shaping follows a zero-phase moving average of the boundary points (the warm search moves
  them in steps); where the reference cannot keep within ``REACH_DEPART`` of the boundary distance (the
  point moves faster than its limits) the departure is flagged as a jump (:func:`departures`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from .._core import reach as core_reach
from .._core.loop import new_ctrl_work
from .._validate import as_vectors, instance_of, real_array, real_number
from ..aiming import aim_angles, line_of_sight, pointing_error
from ..design import Design, as_design
from ..dynamics.model import plant_record
from ..errors import UnreachableError
from ..kinematics.inverse import ik
from ..kinematics.jacobian import inverse_condition
from ..tolerances import (
    ANTICIPATION_BISECT,
    ANTICIPATION_EVERY,
    ANTICIPATION_HORIZON,
    ANTICIPATION_MIN_SLEW,
    ANTICIPATION_SMOOTH,
    ANTICIPATION_STEP,
    CONTROL_SAMPLE_BYTES,
    KALMAN_ACCEL_PSD,
    KALMAN_GATE,
    KALMAN_GATE_RESET,
    MAX_CONTROL_SAMPLES,
    REACH_ARRIVED,
    REACH_DEPART,
    REACH_GLOBAL_EVERY,
    REACH_MARGIN,
    REACH_RATE_SMOOTH,
    REACH_REFINE_EVERY,
    REACH_ROLL_RETURN_RATE,
    REACH_ROLL_STEP,
    REACH_SETTLE,
    REACH_TRACK_DT,
    SMOOTH_BISECT,
)
from ..workspace.feasibility import feasible, joint_angles
from ..workspace.reach import margin_limits, reach_track, reachable
from .track import Track

__all__ = ["KalmanTrack", "kalman_track", "noisy_fixes", "roll_schedule", "shape_reference", "aim_reference",
           "anticipate", "constant_velocity_paths", "reentry_points", "slew_time", "departures",
           "ANTICIPATION_HORIZON", "REACH_DEPART", "reach_error_follow",
           "AimReference", "ReferenceSource", "reference_source", "check_start_pose", "start_pose_problem",
           "control_samples", "MAX_CONTROL_SAMPLES", "CONTROL_SAMPLE_BYTES", "memory_words"]

# (issue 17: these two belong in tolerances.py; defined here until the lead moves them)


def memory_words(nbytes: float) -> str:
    """``nbytes`` in words: ``"12 MB"``, ``"5.5 GB"``, ``"4.1e+04 TB"`` (decimal units)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= size:
            return f"{nbytes / size:.2g} {unit}"
    return f"{nbytes:.0f} B"


def control_samples(duration: float, dt: float) -> float:
    """The control samples of a reference every ``dt`` s over ``duration`` s, ``floor(duration / dt) + 1``, as
    a float (``inf`` when the ratio overflows): the size of :func:`aim_reference`'s arrays."""
    ratio = duration / dt
    return math.floor(ratio) + 1.0 if math.isfinite(ratio) else math.inf


def _sample_cap_words() -> str:
    return (f"at most {MAX_CONTROL_SAMPLES:.3g} ({MAX_CONTROL_SAMPLES * 1e-3 / 3600:.2g} h at 1 kHz, about "
            f"{memory_words(MAX_CONTROL_SAMPLES * CONTROL_SAMPLE_BYTES)})")


def _angles_words(q: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:g}" for v in q) + ") rad"


def start_pose_problem(design: Design, q0: npt.ArrayLike, *, margin: float = REACH_MARGIN) -> str | None:
    """Why the sentry cannot start at ``q0`` (3,) rad on ``design``, in words naming the design, or None.

    The conditions of §5 at ``q0`` (:func:`~parawrist.workspace.feasibility.feasible`, the check with which
    :func:`~parawrist.workspace.workspace_map` refuses a design whose home pose violates one): each one that
    fails, with the leg and its length against the stroke, the joint angle against ``beta``, or the smallest
    gap of a collision; and the home pose's legs against the stroke shrunk by the safe set's ``margin`` m at
    both ends (the aim reference keeps every leg that far inside; with none of its poses near home it
    searches the whole reach at every sample).  Each problem says what to change.
    """
    as_design(design)
    q = as_vectors(q0, "q0")
    if q.shape != (3,):
        raise ValueError(f"q0: expected three angles (roll, pitch, yaw) rad, got shape {q.shape}")
    f = feasible(design, q)
    name = f"design {design.name!r}"
    lo, hi = design.stroke
    why = []
    if not f.stroke:
        d = ik(design, q)
        over = np.maximum(lo - d, d - hi)
        i = int(np.argmax(over))
        why.append(f"leg {i + 1} would be {d[i]:.5f} m long, outside the stroke [{lo:g}, {hi:g}] m (change the "
                   f"stroke or q0)")
    if not f.joint_angle:
        alpha = joint_angles(design, q)
        over = alpha - np.asarray(design.beta)[None, :]
        i, j = (int(k) for k in np.unravel_index(int(np.argmax(over)), over.shape))
        why.append(f"the joint angle of leg {i + 1} at the {('base', 'platform')[j]} is "
                   f"{math.degrees(alpha[i, j]):.3g} deg, above its limit beta[{j}] = "
                   f"{math.degrees(design.beta[j]):.3g} deg ({design.beta[j]:g} rad) (raise beta or change q0)")
    if not f.collision:
        why.append(f"two leg tubes, or a leg and the mast, collide (smallest gap {1e3 * float(f.clearance):.3g} mm; "
                   f"mast_radius {design.mast_radius:g} m, cylinder_outer_radius {design.cylinder_outer_radius:g} m, "
                   f"piston_outer_radius {design.piston_outer_radius:g} m) (shrink the mast or the tubes, or "
                   f"change q0)")
    if why:
        return (f"{name}: the start pose q0 = {_angles_words(q)} is not feasible: " + "; ".join(why)
                + "; the sentry cannot start there")
    d0 = design.home_leg_length
    if not lo + margin <= d0 <= hi - margin:
        end, need = ("minimum", f"at most {d0 - margin:.5f}") if d0 < lo + margin else \
            ("maximum", f"at least {d0 + margin:.5f}")
        return (f"{name}: the home pose needs legs of {d0:.5f} m, within the safe set's {1e3 * margin:g} mm "
                f"margin of the stroke [{lo:g}, {hi:g}] m: the aim reference keeps every leg in "
                f"[{lo + margin:g}, {hi - margin:g}] m and has no safe pose near home (make the stroke's {end} "
                f"{need} m to start; {_travel_advice(design)})")
    return None


def _travel_advice(design: Design) -> str:
    """Words: the stroke (and the cylinder and piston lengths that hold it) that keeps the travel of the
    ``paper-optimized`` preset about the home pose on ``design``: a stroke that only just contains the home
    legs lets the sentry start but reaches almost nothing (a design 1.3 times taller: 0 % of Tab. 2)."""
    base = Design.preset("paper-optimized")
    d0, b0 = design.home_leg_length, base.home_leg_length
    below, above = b0 - base.stroke[0], base.stroke[1] - b0
    lo, hi = round(d0 - below, 5), round(d0 + above, 5)
    scale = hi / base.stroke[1]  # cylinder + piston hold the maximum, the piston fits in the minimum
    cyl, pis = round(base.cylinder_length * scale, 5), round(base.piston_length * scale, 5)
    return (f"to track as far as the paper-optimized preset, keep its travel of {below:.5f} m below and "
            f"{above:.5f} m above home: stroke [{lo:g}, {hi:g}] m, with cylinder_length {cyl:g} m and "
            f"piston_length {pis:g} m")


def check_start_pose(design: Design, q0: npt.ArrayLike, *, margin: float = REACH_MARGIN) -> None:
    """Raise :class:`~parawrist.errors.UnreachableError` with :func:`start_pose_problem`'s words if the sentry
    cannot start at ``q0`` (3,) rad on ``design``; the check of every sentry entry point, before any work."""
    problem = start_pose_problem(design, q0, margin=margin)
    if problem is not None:
        raise UnreachableError(problem)


def noisy_fixes(path: Track, *, rate: float = 25.0, sigma: float = 0.2,
                seed: int | np.random.Generator = 0) -> tuple[np.ndarray, np.ndarray]:
    """Position fixes of the target: times (n,) s and positions (n, 2) m with Gaussian noise.

    ``sigma`` m standard deviation on each coordinate, ``rate`` Hz; ``seed`` is an int or a
    ``numpy.random.Generator``.
    """
    instance_of("path", path, Track)
    rate = real_number("rate", rate, positive=True)
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"sigma: must be >= 0, got {sigma!r} m")
    est = control_samples(path.duration, 1.0 / rate)
    if est > MAX_CONTROL_SAMPLES:
        raise ValueError(f"rate: {rate:g} Hz over the track's {path.duration:.6g} s is {est:.3g} fixes; "
                         f"{_sample_cap_words()}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    t = np.arange(path.start, path.end + 1e-12, 1.0 / rate)
    return t, path.position(t) + sigma * rng.standard_normal((t.size, 2))


@dataclass(frozen=True)
class KalmanTrack:
    """Filtered target state at the requested times.

    position, velocity : (n, 2) m, m/s ; covariance : (n, 4, 4) of (X, Y, Vx, Vy) ;
    rejected : (m,) bool, the fixes the innovation gate refused (:func:`kalman_track`; the first fix,
    which starts the filter, is never rejected), among the fixes received by the last output time
    (the later ones are False) ; nis : (m,) the normalised innovation squared (Mahalanobis distance
    squared, 2 dof) of each fix against the prediction (0 for the first and for those not received) ;
    resets : the times the filter was re-initialised after ``KALMAN_GATE_RESET`` consecutive rejections.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    covariance: np.ndarray
    rejected: np.ndarray | None = None
    nis: np.ndarray | None = None
    resets: int = 0

    @property
    def rejected_fixes(self) -> int:
        """How many fixes the innovation gate refused."""
        return 0 if self.rejected is None else int(np.count_nonzero(self.rejected))


def kalman_track(fix_t: npt.ArrayLike, fix_xy: npt.ArrayLike, t: npt.ArrayLike, *, sigma: float = 0.2,
                 accel_psd: float = KALMAN_ACCEL_PSD, lead: float = 0.0, gate: float | None = KALMAN_GATE,
                 reset_after: int = KALMAN_GATE_RESET) -> KalmanTrack:
    """Constant-velocity Kalman filter of target fixes, evaluated (predicted) at times ``t``.

    State ``(X, Y, Vx, Vy)``; white-acceleration process noise of spectral density
    ``accel_psd`` (m^2/s^3) on each axis; measurement noise ``sigma`` (m).  At each
    output time the estimate uses only the fixes received up to then (causal) and
    is predicted ``lead`` seconds ahead.

    Outlier fixes are gated: a fix whose innovation ``y = z - H x`` has ``y^T S^-1 y > gate``
    (``S = H P H^T + R``; chi-square with 2 dof, :data:`KALMAN_GATE` = 13.8, 99.9 %) is refused (the
    filter only predicts through it) and counted in ``rejected``.  After ``reset_after`` consecutive
    refusals the target really moved off the model (a jump, a hard turn): the filter re-initialises
    on the newest two of them (position the newest fix, velocity their difference, the two-point
    covariance), a track reset counted in ``resets``.  ``gate=None`` takes every fix.

    Parameters
    ----------
    fix_t : (m,) s, increasing ; fix_xy : (m, 2) m
    t : (n,) s, increasing
    gate : float > 0 or None ; reset_after : int >= 1
    """
    fix_t = np.asarray(fix_t, dtype=np.float64)
    fix_xy = np.asarray(fix_xy, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    if fix_t.ndim != 1 or fix_xy.shape != (fix_t.size, 2) or fix_t.size < 1:
        raise ValueError("fix_t, fix_xy: expected (m,) times and (m, 2) positions")
    for name, v in (("sigma", sigma), ("accel_psd", accel_psd), ("lead", lead)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
    if gate is not None and (isinstance(gate, bool) or not (np.isfinite(gate) and gate > 0)):
        raise ValueError(f"gate: must be a positive chi-square threshold or None, got {gate!r}")
    if isinstance(reset_after, bool) or not isinstance(reset_after, (int, np.integer)) or reset_after < 1:
        raise ValueError(f"reset_after: must be an integer >= 1, got {reset_after!r}")
    if not (np.all(np.diff(fix_t) > 0) and np.all(np.diff(t) >= 0)):
        raise ValueError("fix_t, t: times must increase")
    H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    Rm = max(sigma, 1e-9) ** 2 * np.eye(2)

    def F(dt):
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        return f

    def Q(dt):
        q = accel_psd
        a = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q
        out = np.zeros((4, 4))
        out[np.ix_([0, 2], [0, 2])] = a
        out[np.ix_([1, 3], [1, 3])] = a
        return out

    x = np.array([fix_xy[0, 0], fix_xy[0, 1], 0.0, 0.0])
    P = np.diag([Rm[0, 0], Rm[1, 1], 4.0, 4.0])  # 2 m/s prior on the speed
    tk = fix_t[0]
    pos, vel, cov = np.empty((t.size, 2)), np.empty((t.size, 2)), np.empty((t.size, 4, 4))
    rejected, nis = np.zeros(fix_t.size, dtype=bool), np.zeros(fix_t.size)
    run, resets = 0, 0  # consecutive refusals; track resets
    j = 1
    for i, ti in enumerate(t):
        while j < fix_t.size and fix_t[j] <= ti:
            dt = fix_t[j] - tk
            x = F(dt) @ x
            P = F(dt) @ P @ F(dt).T + Q(dt)
            S = H @ P @ H.T + Rm
            Si = np.linalg.inv(S)
            y = fix_xy[j] - H @ x
            nis[j] = d2 = float(y @ Si @ y)
            if gate is not None and d2 > gate:
                rejected[j] = True
                run += 1
                if run >= reset_after:  # the target left the model: start again on the newest two fixes
                    h = fix_t[j] - fix_t[j - 1]
                    x = np.concatenate([fix_xy[j], (fix_xy[j] - fix_xy[j - 1]) / h])
                    r = Rm[0, 0]
                    P = np.zeros((4, 4))
                    P[np.ix_([0, 2], [0, 2])] = P[np.ix_([1, 3], [1, 3])] = [[r, r / h], [r / h, 2 * r / h**2]]
                    run, resets = 0, resets + 1
            else:
                K = P @ H.T @ Si
                x = x + K @ y
                P = (np.eye(4) - K @ H) @ P
                run = 0
            tk = fix_t[j]
            j += 1
        dt = max(ti - tk, 0.0) + lead
        xp = F(dt) @ x
        pos[i], vel[i] = xp[:2], xp[2:]
        cov[i] = F(dt) @ P @ F(dt).T + Q(dt)
    return KalmanTrack(t, pos, vel, cov, rejected, nis, resets)


def roll_schedule(design: Design, pitch: npt.ArrayLike, yaw: npt.ArrayLike, *, roll_max: float = 0.6,
                  n_roll: int = 61, rate_weight: float = 30.0,
                  decimate: int = 50, stroke_margin: float = 0.02, smooth_samples: float = 4.0,
                  margin: float = REACH_MARGIN) -> np.ndarray:
    """A roll angle along an aim sequence that keeps the Jacobian far from singular (beyond the paper).

    Minimises ``sum_k c_k + rate_weight * (roll_k - roll_{k-1})^2`` over a grid of ``n_roll``
    rolls in ``[-roll_max, roll_max]`` by dynamic programming, on every ``decimate``-th
    sample (then interpolated), among the orientations of the safe set (feasible with the stroke
    shrunk by ``margin`` m at both ends; a sample with none costs the same at every roll), with the pose cost
    ``c = -log(inverse_condition) - log(min(1, m / stroke_margin))``: ``m`` (m) is the
    smallest distance of a leg from its stroke limits, so poses that leave the legs less
    than ``stroke_margin`` of travel are avoided (a controller's overshoot must not end the stroke).
    The grid path is smoothed (Gaussian, ``smooth_samples`` decimated samples) and
    interpolated by a cubic spline.

    Parameters
    ----------
    pitch, yaw : (n,) rad

    Returns
    -------
    roll : (n,) rad
    """
    pitch = np.asarray(pitch, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    if not (n_roll >= 3 and roll_max > 0 and decimate >= 1 and rate_weight >= 0):
        raise ValueError("n_roll >= 3, roll_max > 0, decimate >= 1 and rate_weight >= 0 are required")
    idx = np.unique(np.concatenate([np.arange(0, pitch.size, decimate), [pitch.size - 1]]))
    rolls = np.linspace(-roll_max, roll_max, n_roll)
    Q = np.stack(np.broadcast_arrays(rolls[None, :], pitch[idx, None], yaw[idx, None]), axis=-1)
    ic = inverse_condition(design, Q)
    m = float(margin)
    if not (np.isfinite(m) and 0.0 <= m < 0.5 * (design.stroke[1] - design.stroke[0])):
        raise ValueError(f"margin: must lie in [0, half the stroke) m, got {margin!r}")
    ok = feasible(design.replace(stroke=(design.stroke[0] + m, design.stroke[1] - m)), Q).ok
    d = ik(design, Q)
    room = np.minimum(d - design.stroke[0], design.stroke[1] - d).min(axis=-1)
    cost = -np.log(np.maximum(ic, 1e-12)) - np.log(np.clip(room / stroke_margin, 1e-6, 1.0))
    cost = np.where(ok, cost, 1e6)
    trans = rate_weight * (rolls[:, None] - rolls[None, :]) ** 2  # from i to j
    acc = cost[0].copy()
    back = np.zeros((idx.size, n_roll), dtype=int)
    for k in range(1, idx.size):
        tot = acc[:, None] + trans
        back[k] = np.argmin(tot, axis=0)
        acc = tot[back[k], np.arange(n_roll)] + cost[k]
    path = np.empty(idx.size, dtype=int)
    path[-1] = int(np.argmin(acc))
    for k in range(idx.size - 1, 0, -1):
        path[k - 1] = back[k, path[k]]
    # The grid path steps by one roll cell at a time: smooth it (Gaussian, ``smooth`` s) and
    # interpolate with a cubic spline so the roll reference has no kinks for the controllers.
    from scipy.interpolate import CubicSpline
    from scipy.ndimage import gaussian_filter1d

    sm = gaussian_filter1d(rolls[path], sigma=max(smooth_samples, 1e-9), mode="nearest")
    if idx.size < 4:
        return np.interp(np.arange(pitch.size), idx, sm)
    return np.clip(CubicSpline(idx, sm)(np.arange(pitch.size)), -roll_max, roll_max)


def shape_reference(q_target: npt.ArrayLike, dt: float, *, rate_max: npt.ArrayLike, accel_max: npt.ArrayLike,
                    q0: npt.ArrayLike | None = None, gain: float = 50.0,
                    design: Design | None = None, leg_speed_max: float | None = None,
                    safe: bool = False, margin: float = REACH_MARGIN, target_rate: npt.ArrayLike | None = None,
                    free_roll: npt.ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Follow a target angle sequence with bounded rate and acceleration (a second-order tracker).

    The reference's rate is driven towards ``target rate + sign(e) min(gain |e|, sqrt(2 a_max |e|))``
    (``e`` the remaining error): far away that is the fastest approach that can still brake
    in time, close in a first-order convergence at ``gain`` 1/s, with no chatter.  Rates are
    capped at ``rate_max`` (rad/s, (3,)) and accelerations at ``accel_max`` (rad/s^2, (3,)); with
    ``design`` and ``leg_speed_max`` (m/s) the rate is also scaled down so that no leg
    of the reference moves faster than that.  With ``safe`` (needs ``design``; every target must then
    be in the safe set, e.g. from :func:`aim_reference`), a step that would leave the safe set
    (feasible with the stroke shrunk by ``margin`` m) is repaired: the nearer of the same barrel
    direction at the nearest feasible roll and the first feasible point on the segment to that
    sample's target; its rate is the step taken.  A compiled loop (:func:`parawrist._core.reach.shape_safe`).

    Parameters
    ----------
    q_target : (n, 3) rad
    dt : float, s
    target_rate : (n, 3) rad/s, optional
        The targets' rates the tracker feeds forward; default their central differences
        (``numpy.gradient``).
    free_roll : (n,) bool, optional
        With ``safe``: the samples whose target's roll is free, only its barrel direction (pitch, yaw)
        mattering (every sample of :func:`aim_reference`: in reach or on the boundary, the pointing
        error does not depend on the roll).  There, if the reference cannot roll to the target's roll
        over that direction (its arc of feasible rolls is another one), it keeps its own roll, moved
        only where its arc's edge pushes it.  Default: none.

    A reference blocked from its target (held for 0.1 s, the straight way leaving the safe set) plans a
    feasible path over a grid of the orientations and follows it to where the target will be when it
    arrives (:func:`parawrist._core.reach.shape_safe`).

    Returns
    -------
    q, qd, qdd : (n, 3) rad, rad/s, rad/s^2
    """
    q_target = np.ascontiguousarray(q_target, dtype=np.float64)
    if q_target.ndim != 2 or q_target.shape[1] != 3 or q_target.shape[0] < 1 or not np.all(np.isfinite(q_target)):
        raise ValueError(f"q_target: expected (n, 3) finite angles with n >= 1, got shape {q_target.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be positive, got {dt!r} s")
    n = q_target.shape[0]
    rmax = np.ascontiguousarray(np.broadcast_to(np.asarray(rate_max, dtype=np.float64), (3,)))
    amax = np.ascontiguousarray(np.broadcast_to(np.asarray(accel_max, dtype=np.float64), (3,)))
    if np.any(rmax <= 0) or np.any(amax <= 0):
        raise ValueError("rate_max, accel_max: must be positive")
    if safe and design is None:
        raise ValueError("safe: needs the design (design=...)")
    if target_rate is None:
        tgt_rate = np.gradient(q_target, dt, axis=0) if n > 1 else np.zeros_like(q_target)
    else:
        tgt_rate = np.asarray(target_rate, dtype=np.float64)
        if tgt_rate.shape != q_target.shape or not np.all(np.isfinite(tgt_rate)):
            raise ValueError(f"target_rate: expected finite rates of shape {q_target.shape}, got {tgt_rate.shape}")
    start = np.ascontiguousarray(q_target[0] if q0 is None else np.asarray(q0, dtype=np.float64))
    leg_max = float(leg_speed_max) if design is not None and leg_speed_max is not None else 0.0
    geom_design = design if design is not None else Design.preset("paper-optimized")  # (only typed when unused)
    geo = plant_record(geom_design).geo
    _, lims = margin_limits(geom_design, margin)
    nroll = max(3, int(np.ceil(2.0 * np.pi / REACH_ROLL_STEP - 1e-9)))
    q = np.empty_like(q_target)
    qd = np.empty_like(q_target)
    qdd = np.empty_like(q_target)
    if free_roll is None:
        free = np.zeros(n, dtype=np.bool_)
    else:
        free = np.ascontiguousarray(free_roll, dtype=np.bool_)
        if free.shape != (n,):
            raise ValueError(f"free_roll: expected ({n},) flags, one per sample, got shape {free.shape}")
    core_reach.shape_safe(q_target, np.ascontiguousarray(tgt_rate), start, float(dt), rmax, amax, float(gain), geo,
                          new_ctrl_work(), leg_max, bool(safe), geom_design.packed_geometry, lims, nroll, free,
                          q, qd, qdd)
    return q, qd, qdd


#: The inputs of a reference other than the design, track, period and fixes, in words (the order of the checks).
_OPTION_WORDS = {"roll": "roll", "mount_height": "mount height", "target_height": "target height",
                 "q0": "start pose q0", "kalman": "Kalman filter options", "rate_max": "rate limits", "accel_max": "acceleration limits",
                 "leg_speed_fraction": "leg speed fraction", "safe": "safe setting", "margin": "stroke margin"}


@dataclass(frozen=True, eq=False)
class ReferenceSource:
    """What an :class:`AimReference` was built from (:func:`aim_reference`'s inputs, SI), to tell whether a
    reference handed to a run is that run's own (:func:`reference_source` makes one without building).

    design : Design ; track : Track ; dt : s, the control period ; fixes : (times (m,) s, positions (m, 2) m)
    or None ; options : the other inputs by name (``roll``, ``mount_height``, ``target_height`` (None with
    the track's ``z``), ``q0``, ``kalman`` (None without fixes), ``rate_max``, ``accel_max``,
    ``leg_speed_fraction``, ``safe``, ``margin``), as plain floats and tuples.
    """

    design: Design
    track: Track
    dt: float
    fixes: tuple[np.ndarray, np.ndarray] | None
    options: dict[str, Any]

    def mismatch(self, wanted: ReferenceSource, label: str = "wanted") -> str | None:
        """The first input in which this source differs from ``wanted``, in words (``"control period: 0.002 s,
        wanted 0.001 s"``, ``label`` naming the wanted one), or None when they are the same: the design
        compared field by field but its name, the track by its times, positions and heights (not its name)."""
        if self.dt != wanted.dt:
            return f"control period: {self.dt!r} s, {label} {wanted.dt!r} s"
        a, b = self.track, wanted.track
        for what, x, y, unit in (("times t", a.t, b.t, "s"), ("positions xy", a.xy, b.xy, "m"),
                                 ("heights z", a.z, b.z, "m")):
            if x is None or y is None:
                if (x is None) != (y is None):
                    return (f"track: {what} {'absent' if x is None else 'given'}, "
                            f"{label} {'absent' if y is None else 'given'}")
                continue
            if x.shape != y.shape:
                return f"track: {x.shape[0]} rows, {label} {y.shape[0]} ({a!r}, {label} {b!r})"
            if not np.array_equal(x, y):
                k = int(np.flatnonzero(np.any((x != y).reshape(x.shape[0], -1), axis=1))[0])
                return (f"track: {what} differ from row {k}: {x[k].tolist()!r} {unit}, {label} "
                        f"{y[k].tolist()!r} {unit}")
        for f in fields(Design):
            va, vb = getattr(self.design, f.name), getattr(wanted.design, f.name)
            if f.name != "name" and va != vb:
                return (f"design: {f.name} {va!r} (of {self.design.name!r}), {label} {vb!r} "
                        f"(of {wanted.design.name!r})")
        fa, fb = self.fixes, wanted.fixes
        if (fa is None) != (fb is None) or (fa is not None and fb is not None and not (
                np.array_equal(fa[0], fb[0]) and np.array_equal(fa[1], fb[1]))):
            def words(f):
                return "the true position" if f is None else f"{f[0].size} noisy fixes"
            if fa is not None and fb is not None:
                return (f"target fixes (noise, fix_rate, seed): other {words(fa)} than {label} "
                        f"({fb[0].size})")
            return f"target fixes (noise, fix_rate, seed): {words(fa)}, {label} {words(fb)}"
        for key, words_of in _OPTION_WORDS.items():
            if self.options.get(key) != wanted.options.get(key):
                return f"{words_of} ({key}): {self.options.get(key)!r}, {label} {wanted.options.get(key)!r}"
        return None


def _triple(name: str, v: Any) -> tuple[float, float, float]:
    a = real_array(name, v)
    a = np.broadcast_to(a, (3,)) if a.ndim == 0 else a
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected one finite value or three (one per axis), got {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


def reference_source(design: Design, path: Track, dt: float, *, roll: str | float = "schedule",
                     fixes: tuple[npt.ArrayLike, npt.ArrayLike] | None = None, kalman: Mapping | None = None,
                     mount_height: float = 3.0, target_height: float = 1.5,
                     rate_max: npt.ArrayLike = (3.0, 3.0, 3.0), accel_max: npt.ArrayLike = (60.0, 60.0, 60.0),
                     q0: npt.ArrayLike = (0.01, 0.0, 0.0), leg_speed_fraction: float = 0.5, safe: bool = True,
                     margin: float = REACH_MARGIN) -> ReferenceSource:
    """The :class:`ReferenceSource` :func:`aim_reference` records for these arguments (the same checks, no work).

    Raises
    ------
    TypeError
        ``design`` not a Design, ``path`` not a Track, ``fixes`` not None or a pair, ``kalman`` not a mapping.
    ValueError
        Naming the argument: ``dt`` not a finite positive number, ``roll``, ``q0``, ``margin`` ... bad.
    """
    as_design(design)
    instance_of("path", path, Track)
    dt = real_number("dt", dt, positive=True)
    if isinstance(roll, str):
        if roll != "schedule":
            raise ValueError(f"roll: expected 'schedule' or a number, got {roll!r}")
        roll_v: str | float = roll
    else:
        roll_v = real_number("roll", roll)
    if fixes is not None:
        if not isinstance(fixes, (tuple, list)) or len(fixes) != 2:
            raise TypeError(f"fixes: expected None or a (times, positions) pair, got {type(fixes).__name__}")
        fix = (np.array(fixes[0], dtype=np.float64), np.array(fixes[1], dtype=np.float64))
        for a in fix:
            a.setflags(write=False)
    else:
        fix = None
    kal = None
    if kalman is not None and not isinstance(kalman, Mapping):
        raise TypeError(f"kalman: expected None or a mapping of kalman_track's options, got {type(kalman).__name__}")
    if fix is not None:
        opts = {"sigma": 0.2, "accel_psd": KALMAN_ACCEL_PSD, "lead": 0.0}
        unknown = sorted(set(kalman or {}) - set(opts))
        if unknown:
            raise ValueError(f"kalman: unknown option(s) {unknown}; kalman_track takes {sorted(opts)}")
        opts.update(kalman or {})
        kal = tuple((k, real_number(f"kalman[{k!r}]", v)) for k, v in sorted(opts.items()))
    q = as_vectors(q0, "q0")
    if q.shape != (3,):
        raise ValueError(f"q0: expected three angles (roll, pitch, yaw) rad, got shape {q.shape}")
    m, _ = margin_limits(design, margin)
    options = {"roll": roll_v, "mount_height": real_number("mount_height", mount_height),
               "target_height": None if path.z is not None else real_number("target_height", target_height),
               "q0": (float(q[0]), float(q[1]), float(q[2])), "kalman": kal,
               "rate_max": _triple("rate_max", rate_max), "accel_max": _triple("accel_max", accel_max),
               "leg_speed_fraction": real_number("leg_speed_fraction", leg_speed_fraction), "safe": bool(safe),
               "margin": m}
    return ReferenceSource(design, path, dt, fix, options)


@dataclass(frozen=True)
class AimReference:
    """The reference handed to every controller, sampled at the control rate.

    t : (n,) s ; q, qd, qdd : (n, 3) rad, rad/s, rad/s^2 ; target_xy : (n, 2) m (true position)
    aim_xy : (n, 2) m (the position the aim uses: true, or filtered and predicted)
    target_z : (n,) m, the aim point's height above the ground from the track's ``z``, or None
    (the scenario's ``target_height``)
    reachable : (n,) bool, the *true* target's line of sight is reachable at that instant (some
    feasible orientation, any roll, 2 mm stroke margin); default all True
    reach_error : (n,) rad, the nearest-feasible pointing error of the true line of sight (0 where
    reachable): the least pointing error any safe aim can have; default 0
    aim_q : (n, 3) rad, the safe target the shaping follows (feasible at every sample: along the aimed
    line of sight where it is reachable, the nearest feasible orientation elsewhere, the re-entry point
    where anticipating; along the boundary the shaping follows its moving average, within ~1e-4 rad);
    default ``q``
    aim_jump : (n,) bool, the nearest feasible aim jumped to another part of the reach boundary at that
    sample (a slew the reference and the controllers must make); default all False
    anticipating : (n,) bool, the aim waits at the point where the target's predicted path re-enters the reach
    instead of following the boundary (``CONVENTIONS.md``'s one exception; :func:`anticipate`): left out of
    the boundary-distance measures (the trajectory CSV's ``anticipating``); default all False
    source : ReferenceSource or None, what :func:`aim_reference` built it from (design, track, control
    period, fixes and options), which :func:`~parawrist.sentry.scenario.run_scenario` compares with its
    scenario's; None for a reference made by hand (then only its times are compared)
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    target_xy: np.ndarray
    aim_xy: np.ndarray
    target_z: np.ndarray | None = None
    reachable: np.ndarray = None  # type: ignore[assignment]  # filled in __post_init__
    reach_error: np.ndarray = None  # type: ignore[assignment]
    aim_q: np.ndarray = None  # type: ignore[assignment]
    aim_jump: np.ndarray = None  # type: ignore[assignment]
    source: ReferenceSource | None = None
    anticipating: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0]
        if self.reachable is None:
            object.__setattr__(self, "reachable", np.ones(n, dtype=bool))
        if self.reach_error is None:
            object.__setattr__(self, "reach_error", np.zeros(n))
        if self.aim_q is None:
            object.__setattr__(self, "aim_q", self.q)
        if self.aim_jump is None:
            object.__setattr__(self, "aim_jump", np.zeros(n, dtype=bool))
        if self.anticipating is None:
            object.__setattr__(self, "anticipating", np.zeros(n, dtype=bool))
        for name, shape in (("reachable", (n,)), ("reach_error", (n,)), ("aim_q", (n, 3)), ("aim_jump", (n,)),
                            ("anticipating", (n,))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name}: expected shape {shape} (one per sample), got {np.shape(getattr(self, name))}")

    def head(self, n: int) -> AimReference:
        """The first ``n`` samples."""
        return AimReference(self.t[:n], self.q[:n], self.qd[:n], self.qdd[:n], self.target_xy[:n], self.aim_xy[:n],
                            None if self.target_z is None else self.target_z[:n], self.reachable[:n],
                            self.reach_error[:n], self.aim_q[:n], self.aim_jump[:n], self.source,
                            self.anticipating[:n])


def _continuous_yaw(q: np.ndarray, jump: np.ndarray) -> None:
    """Unwrap the yaw of ``q`` (n, 3) in place (only where a step exceeds pi: elsewhere bit for bit), but
    not into the samples flagged in ``jump`` (n,).

    Safe targets come with yaw in (-pi, pi]; a continuous path through yaw = pi keeps going (a design
    whose reach spans it).  At a jump of the nearest boundary point the yaw is already the one of the
    feasible path the slew takes (``_core.reach.aim_track``: possibly the long way round, through the
    front), which unwrapping would turn into the short way through the unreachable back.
    """
    if q.shape[0] < 2:
        return
    d = np.diff(q[:, 2])
    wrap = (np.abs(d) > np.pi) & ~jump[1:]
    if np.any(wrap):
        corr = np.where(wrap, -2.0 * np.pi * np.round(d / (2.0 * np.pi)), 0.0)
        q[1:, 2] += np.cumsum(corr)


def _blend_fixes(t: np.ndarray, pos: np.ndarray, vel: np.ndarray, fix_t: np.ndarray) -> np.ndarray:
    """The filtered positions (n, 2) m with each fix's correction blended in over the samples until the next fix.

    The Kalman estimate at the control instants ``t`` (n,) s is a constant-velocity prediction between
    fixes (``pos``, ``vel`` (n, 2)) that jumps at every fix: a step of the aim angles at 25 Hz whose
    rate and acceleration the shaping turns into steps of the reference's acceleration, and the
    controllers into force reversals at every fix.  Between two fixes (the samples ``s .. e`` after fix
    ``j``) the aim takes ``(1 - w) old + w new``: ``old`` the previous fix's prediction carried on,
    ``new`` this one's, ``w`` the quintic smootherstep ``6 x^5 - 15 x^4 + 10 x^3`` of
    ``x = (k - s + 1) / (e - s + 1)``, so that the aim is continuous in position, rate and acceleration
    and is the filter's own estimate at the last sample before the next fix.
    """
    n = t.size
    seg = np.searchsorted(fix_t, t, side="right")  # the fixes received by each sample
    out = pos.copy()
    if n < 2:
        return out
    starts = np.nonzero(np.diff(seg) != 0)[0] + 1  # the samples at which a new fix arrives
    bounds = np.append(starts, n)
    for a, b in zip(bounds[:-1], bounds[1:]):
        p = a - 1  # the last sample of the previous fix's prediction
        k = np.arange(a, b)
        old = pos[p] + vel[p] * (t[k] - t[p])[:, None]
        x = (k - a + 1) / (b - a)
        w = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
        out[a:b] = old + w[:, None] * (pos[a:b] - old)
    return out


def _box(x: np.ndarray, w: int) -> np.ndarray:
    """Centred moving average of ``x`` (n, 3) over ``2 w + 1`` samples (shorter at the ends)."""
    n = x.shape[0]
    c = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    lo = np.clip(np.arange(n) - w, 0, n)
    hi = np.clip(np.arange(n) + w + 1, 0, n)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def _dilate(mask: np.ndarray, w: int) -> np.ndarray:
    """(n,) bool: samples within ``w`` samples of a True sample of ``mask`` (n,)."""
    n = mask.shape[0]
    c = np.concatenate([[0], np.cumsum(mask, dtype=np.int64)])
    k = np.arange(n)
    return (c[np.clip(k + w + 1, 0, n)] - c[np.clip(k - w, 0, n)]) > 0


def _boundary_rate(q_target: np.ndarray, dt: float, along: np.ndarray, jump: np.ndarray) -> np.ndarray:
    """The targets' rates (n, 3) rad/s for the shaping: central differences, smoothed along the reach boundary.

    Out of reach (``along`` (n,) bool) the nearest feasible target comes from a search that refines it in
    small steps (a few 1e-5 rad every tens of samples): their central differences are rate spikes of
    0.01-0.03 rad/s for two samples, which the shaping turned into acceleration steps of 10-30 rad/s^2
    and the controllers into force reversals.  There (and ``REACH_RATE_SMOOTH`` s around) the rate is
    a triangular moving average over ``2 REACH_RATE_SMOOTH`` s; not across a jump of the boundary point
    (``jump`` (n,) bool: the slew keeps its own rate).  Elsewhere the differences are unchanged.
    """
    g = np.gradient(q_target, dt, axis=0) if q_target.shape[0] > 1 else np.zeros_like(q_target)
    if not np.any(along):
        return g
    w = max(1, int(round(REACH_RATE_SMOOTH / dt)))
    use = _dilate(along, w)
    if np.any(jump):
        use &= ~_dilate(jump, 2 * w)
    sm = _box(_box(g, w), w)
    g[use] = sm[use]
    return g


def constant_velocity_paths(xy: npt.ArrayLike, velocity: npt.ArrayLike, *, horizon: float = ANTICIPATION_HORIZON,
                            step: float = ANTICIPATION_STEP) -> tuple[np.ndarray, np.ndarray]:
    """The target's predicted paths: from each position ``xy`` (n, 2) m on at its ``velocity`` (n, 2) m/s.

    Returns the lead times ``s`` (m,) s (``step``, ``2 step``, ... up to ``horizon``) and the predicted
    positions (n, m, 2) m, ``xy + s velocity``: what a causal aim knows (a target filter's state).
    """
    xy = np.asarray(xy, dtype=np.float64)
    v = np.asarray(velocity, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or v.shape != xy.shape:
        raise ValueError(f"xy, velocity: expected two (n, 2) arrays, got shapes {xy.shape} and {v.shape}")
    horizon = real_number("horizon", horizon, positive=True)
    step = real_number("step", step, positive=True)
    m = max(1, int(math.floor(horizon / step + 1e-9)))
    s = step * np.arange(1, m + 1)
    return s, xy[:, None, :] + s[None, :, None] * v[:, None, :]


def slew_time(dq: npt.ArrayLike, rate_max: npt.ArrayLike, accel_max: npt.ArrayLike) -> np.ndarray:
    """The time (...) s of a rest-to-rest slew by ``dq`` (..., 3) rad at the rate and acceleration limits (3,)
    rad/s, rad/s^2 (accelerate, coast at the rate limit, brake), that of the slowest axis."""
    d = np.abs(np.asarray(dq, dtype=np.float64))
    r = np.broadcast_to(np.asarray(rate_max, dtype=np.float64), (3,))
    a = np.broadcast_to(np.asarray(accel_max, dtype=np.float64), (3,))
    tt = np.where(d >= r * r / a, d / r + r / a, 2.0 * np.sqrt(d / a))
    return np.asarray(tt.max(axis=-1))


def reentry_points(design: Design, s: np.ndarray, paths: np.ndarray, now: np.ndarray, height: np.ndarray,
                   roll: np.ndarray, *, mount_height: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Where each predicted path first enters the reach: its lead time (k,) s (``inf`` if it does not
    within ``s[-1]``) and the feasible orientation (k, 3) rad pointing there (roll nearest ``roll`` (k,) rad).

    ``s`` (m,) s, ``paths`` (k, m, 2) m (e.g. :func:`constant_velocity_paths`) from the positions ``now``
    (k, 2) m (lead 0, out of reach), aimed at ``height`` (k,) m above the ground.  The first reachable point
    of each path is bisected (``ANTICIPATION_BISECT`` steps) against the one before it, the path straight
    in between.
    """
    k, m = paths.shape[0], s.size
    lead = np.full(k, np.inf)
    q = np.zeros((k, 3))
    if k == 0 or m == 0:
        return lead, q

    def reach(p: np.ndarray, h: np.ndarray, r: np.ndarray) -> Any:
        los = line_of_sight(p[..., 0].ravel(), p[..., 1].ravel(), mount_height=mount_height, target_height=h)
        return reachable(design, los, margin=margin, roll=r)

    ok = reach(paths, np.repeat(height, m), np.repeat(roll, m)).ok.reshape(k, m)
    rows = np.flatnonzero(ok.any(axis=1))
    if rows.size == 0:
        return lead, q
    j = np.argmax(ok[rows], axis=1)
    s_hi, p_hi = s[j], paths[rows, j]
    before = np.maximum(j - 1, 0)
    s_lo = np.where(j > 0, s[before], 0.0)
    p_lo = np.where((j > 0)[:, None], paths[rows, before], now[rows])
    for _ in range(ANTICIPATION_BISECT):
        s_mid, p_mid = 0.5 * (s_lo + s_hi), 0.5 * (p_lo + p_hi)
        r = reach(p_mid, height[rows], roll[rows]).ok
        s_hi, p_hi = np.where(r, s_mid, s_hi), np.where(r[:, None], p_mid, p_hi)
        s_lo, p_lo = np.where(r, s_lo, s_mid), np.where(r[:, None], p_lo, p_mid)
    lead[rows] = s_hi
    q[rows] = reach(p_hi, height[rows], roll[rows]).q
    return lead, q




def anticipate(design: Design, t: np.ndarray, q_target: np.ndarray, ok: np.ndarray, s: np.ndarray,
               paths: np.ndarray, now: np.ndarray, height: np.ndarray, *, rate_max: npt.ArrayLike,
               accel_max: npt.ArrayLike, mount_height: float, margin: float = REACH_MARGIN,
               every: float = ANTICIPATION_EVERY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The aim out of reach with the conventions' one exception: waiting at the predicted re-entry point.

    ``t`` (n,) s; ``q_target`` (n, 3) rad, the safe targets (the nearest feasible orientation out of reach,
    yaw continuous); ``ok`` (n,) bool, the aimed line of sight reachable; ``s`` (m,) s and ``paths``
    (n, m, 2) m, the target's predicted path from each sample's position ``now`` (n, 2) m (only the samples
    out of reach are read; :func:`constant_velocity_paths` is causal); ``height`` (n,) m, the aim height.
    Out of reach, every ``every`` s, the first point of the prediction in reach is found
    (:func:`reentry_points`); the aim starts to anticipate when that re-entry is no further ahead than the
    slew to it from the boundary point takes at ``rate_max``, ``accel_max`` (:func:`slew_time`; a slew
    longer than ``ANTICIPATION_MIN_SLEW``), nor than
    ``s[-1]`` (at most ``ANTICIPATION_HORIZON``), and keeps anticipating while the prediction still
    re-enters within the horizon, until the target is back in reach (only the run of predictions that leads
    into the return, or into the track's end, counts).  Between predictions the point is interpolated.

    Returns the targets (n, 3) rad (the re-entry orientation where anticipating, its yaw the turn nearest
    the aim's yaw at the return, its roll the turn nearest the boundary's), ``anticipating`` (n,) bool and
    ``start`` (n,) bool (the first sample of each anticipation: the aim leaves the boundary there, a slew).
    """
    n = t.size
    out = q_target.copy()
    antic = np.zeros(n, dtype=bool)
    start = np.zeros(n, dtype=bool)
    if n < 2 or np.all(ok) or s.size == 0:
        return out, antic, start
    dt = float(t[1] - t[0])
    stride = max(1, int(round(every / dt)))
    flips = np.diff(np.concatenate([[1], ok.astype(np.int8), [1]]))
    exits, returns = np.flatnonzero(flips < 0), np.flatnonzero(flips > 0)
    for a, b in zip(exits, returns):  # the out-of-reach runs [a, b); b == n: the track ends out of reach
        ks = np.arange(a, b, stride)
        if ks[-1] != b - 1:
            ks = np.append(ks, b - 1)
        lead, q_re = reentry_points(design, s, paths[ks], now[ks], height[ks], q_target[ks, 0],
                                    mount_height=mount_height, margin=margin)
        ref_yaw = q_target[b, 2] if b < n else q_target[ks, 2]
        q_re[:, 2] += 2.0 * np.pi * np.round((ref_yaw - q_re[:, 2]) / (2.0 * np.pi))
        q_re[:, 0] += 2.0 * np.pi * np.round((q_target[ks, 0] - q_re[:, 0]) / (2.0 * np.pi))
        need = slew_time(q_re - q_target[ks], rate_max, accel_max)
        on = np.zeros(ks.size, dtype=bool)
        going = False
        for i in range(ks.size):
            going = bool(np.isfinite(lead[i]) and lead[i] <= s[-1]
                         and (going or ANTICIPATION_MIN_SLEW < need[i] and lead[i] <= need[i]))
            on[i] = going
        if not on[-1]:
            continue
        first = ks.size - 1
        while first > 0 and on[first - 1]:
            first -= 1
        k0 = int(ks[first])
        seg = np.arange(k0, b)
        kk, qq = ks[first:], q_re[first:]
        if kk.size >= 2:  # C2 between the predictions: a kink of linear interpolation is a rate step
            from scipy.interpolate import CubicSpline
            from scipy.ndimage import gaussian_filter1d

            # the predictions step with the track's velocity (a CSV track: every row, 20 ms): averaged over
            # ANTICIPATION_SMOOTH predictions (as the boundary's 50 ms average) those steps are not rate steps
            qq = gaussian_filter1d(qq, sigma=ANTICIPATION_SMOOTH, axis=0, mode="nearest")
            out[seg] = CubicSpline(kk, qq, axis=0)(np.clip(seg, kk[0], kk[-1]))
        else:
            out[seg] = qq[0]
        antic[seg] = True
        start[k0] = True
    return out, antic, start


def departures(q: np.ndarray, q_target: np.ndarray, los: np.ndarray, distance: np.ndarray, along: np.ndarray, *,
               tol: float = REACH_DEPART) -> np.ndarray:
    """(n,) bool: the first sample of each run of samples ``along`` (n,) bool (out of reach, on the boundary)
    at which the shaped reference ``q`` (n, 3) rad points at ``los`` (n, 3) more than ``tol`` rad farther than
    the boundary's ``distance`` (n,) rad (that of its target ``q_target`` (n, 3) rad), or nearer: the boundary
    point moves faster than the reference's limits let it follow (e.g. a target walking under the mount: the
    nearest point swings 40 deg of yaw in 0.3 s), or jumps away to another part of the boundary while the
    reference still points from the old one (there the reference's error is below the boundary distance, by
    0.16 deg straight under the mount, 20 ms before it falls behind); not within a departure already flagged (until every Euler
    angle of ``q`` is within ``REACH_ARRIVED`` of its target, the arrival of the metrics' jump window).
    Flagged as jumps (``AimReference.aim_jump``): the reference slews after the point until it has arrived."""
    out = np.zeros(q.shape[0], dtype=bool)
    if not np.any(along):
        return out
    far = along & (np.abs(pointing_error(q, los) - distance) > tol)
    arrived = np.flatnonzero(np.abs(q_target - q).max(axis=1) < REACH_ARRIVED)
    pending = -1  # the sample until which the last departure lasts (the reference has not arrived yet)
    for k in np.flatnonzero(far & ~np.concatenate([[False], far[:-1]])):
        if k < pending:
            continue
        out[k] = True
        a = np.searchsorted(arrived, k)
        pending = int(arrived[a]) if a < arrived.size else q.shape[0]
    return out


def _anticipation(design: Design, path: Track, t: np.ndarray, xy: np.ndarray, vel: np.ndarray | None,
                  out: np.ndarray, q_target: np.ndarray, height: Any, rate_max: npt.ArrayLike,
                  accel_max: npt.ArrayLike, mount_height: float, margin: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`anticipate` on the constant-velocity prediction (:func:`constant_velocity_paths`) from the aimed
    position ``xy`` (n, 2) m at the velocity ``vel`` (n, 2) m/s (the filter's; None: the track's own), at
    the samples out of reach ``out`` (n,) bool: the targets (n, 3) rad, ``anticipating`` and the starts (n,)."""
    v = np.zeros_like(xy)
    v[out] = path.velocity(t[out]) if vel is None else vel[out]
    s, paths = constant_velocity_paths(xy, v)
    h = np.broadcast_to(np.asarray(height, dtype=np.float64), t.shape)
    return anticipate(design, t, q_target, ~out, s, paths, xy, h, rate_max=rate_max, accel_max=accel_max,
                      mount_height=mount_height, margin=margin)


def reach_error_follow(q_follow: np.ndarray, q_target: np.ndarray, los: np.ndarray, error: Any) -> np.ndarray:
    """The boundary distance (n,) rad of the targets the shaping follows, ``q_follow`` (n, 3) rad: ``error``
    (n,) rad (that of ``q_target``) but where the two differ, there the pointing error of ``q_follow`` at
    ``los`` (n, 3)."""
    out = np.array(error, dtype=np.float64)
    moved = np.any(q_follow != q_target, axis=1)
    if np.any(moved):
        out[moved] = pointing_error(q_follow[moved], los[moved])
    return out


def _smooth_boundary(design: Design, q_target: np.ndarray, dt: float, along: np.ndarray, slews: np.ndarray,
                     margin: float) -> np.ndarray:
    """The targets (n, 3) rad the shaping follows: ``q_target`` (n, 3) rad, along the reach boundary (``along``
    (n,) bool) its triangular moving average over ``2 REACH_RATE_SMOOTH`` s (as the rates of
    :func:`_boundary_rate`) where the whole window lies along the boundary and away from the slews
    (``slews`` (n,) bool); where the average leaves the safe set (``margin`` m), the safe point nearest it
    on the way from the target (bisected, ``SMOOTH_BISECT`` steps).

    The warm boundary search moves the nearest point in steps: between two refinements (every 15-50
    samples) it lags the nearest point by up to one sample's motion and then catches up, a doubled step
    that the shaping's gain (50 1/s) turns into an acceleration spike of 10-25 rad/s^2 and the model-based
    controllers into force reversals (1.8 % of the steps on a target circling just out of reach).  The
    average is zero-phase; along a smooth boundary it differs from the boundary point by the curvature
    of the path over the window (~1e-6 rad) and by the steps it spreads (~1e-4 rad).
    """
    w = max(1, int(round(REACH_RATE_SMOOTH / dt)))
    use = along & ~_dilate(~along, 2 * w)
    if np.any(slews):
        use &= ~_dilate(slews, 2 * w)
    if not np.any(use):
        return q_target
    sm = _box(_box(q_target, w), w)
    lo, hi = design.stroke
    shrunk = design.replace(stroke=(lo + margin, hi - margin))
    idx = np.flatnonzero(use)
    raw, avg = q_target[idx], sm[idx]
    ok = feasible(shrunk, avg).ok
    good = np.where(ok, 1.0, 0.0)  # the fraction of the way to the average that is safe (the raw target is)
    bad = np.where(ok, 1.0, 1.0)
    todo = ~ok
    for _ in range(SMOOTH_BISECT if np.any(todo) else 0):
        f = 0.5 * (good[todo] + bad[todo])
        r = feasible(shrunk, raw[todo] + f[:, None] * (avg[todo] - raw[todo])).ok
        g, b = good[todo], bad[todo]
        good[todo], bad[todo] = np.where(r, f, g), np.where(r, b, f)
    out = q_target.copy()
    out[idx] = raw + good[:, None] * (avg - raw)
    return out


def aim_reference(design: Design, path: Track, dt: float, *, roll: str | float = "schedule",
                  fixes: tuple[np.ndarray, np.ndarray] | None = None,
                  kalman: dict | None = None, mount_height: float = 3.0, target_height: float = 1.5,
                  rate_max: npt.ArrayLike = (3.0, 3.0, 3.0), accel_max: npt.ArrayLike = (60.0, 60.0, 60.0),
                  q0: npt.ArrayLike = (0.01, 0.0, 0.0),
                  leg_speed_fraction: float = 0.5, safe: bool = True, margin: float = REACH_MARGIN) -> AimReference:
    """Build the sentry's aim reference at the control rate.

    Parameters
    ----------
    design : Design
    path : Track
        The target's track; the reference runs from its first time to its last, every ``dt``.
        Its ``z`` (if any) is the aim height, else ``target_height``.
    dt : float, s
        Control period.
    roll : ``"schedule"`` | float
        The free roll about the barrel: a conditioning-aware schedule (:func:`roll_schedule`)
        or a constant (the paper's 0.01 rad); either is the *preferred* roll, replaced per sample
        by the nearest feasible one where it is not feasible (with ``safe``).
    fixes : (times, positions) or None
        Noisy target fixes; None uses the true position (perfect tracking sensor).
    kalman : dict, optional
        Options of :func:`kalman_track` (``sigma``, ``accel_psd``, ``lead``).
    rate_max, accel_max : (3,) rad/s, rad/s^2
        Limits of the reference shaping.
    leg_speed_fraction : float
        The reference never asks a leg to move faster than this fraction of
        ``design.max_speed`` (margin for the feedback's own corrections).
    q0 : (3,) rad
        The initial orientation (the reference starts there and slews).
    safe : bool
        Keep every sample in the safe set (feasible with ``margin`` m of stroke at both ends): feasible
        rolls, the nearest feasible orientation out of reach, shaping repaired where a step would
        leave it (module docstring).  False: the aim angles as they are (the reference may leave the
        reach), shaped without checks; ``reachable`` and ``reach_error`` are recorded either way.
    margin : float, m
        The safe set's stroke margin (the conventions' 2 mm).

    Returns
    -------
    AimReference
        Its ``reachable`` and ``reach_error`` are those of the true target (with noisy fixes the aim
        follows the filtered one); its ``source`` records these inputs (:class:`ReferenceSource`).

    Raises
    ------
    TypeError
        ``design`` not a Design, ``path`` not a Track, ``fixes`` or ``kalman`` of the wrong kind.
    ValueError
        Naming the argument, before any work: ``dt`` not a finite positive number (not a bool), or so
        short that the reference would have more than :data:`MAX_CONTROL_SAMPLES` samples (the message
        says how many and about how much memory), or longer than the track (fewer than two samples); a
        bad ``roll``, ``q0``, ``margin``, ...
    parawrist.errors.UnreachableError
        The sentry cannot start at ``q0`` on ``design`` (:func:`check_start_pose`: a condition of §5 fails
        there, or the home pose's legs are within ``margin`` of the stroke).
    """
    source = reference_source(design, path, dt, roll=roll, fixes=fixes, kalman=kalman, mount_height=mount_height,
                              target_height=target_height, rate_max=rate_max, accel_max=accel_max, q0=q0,
                              leg_speed_fraction=leg_speed_fraction, safe=safe, margin=margin)
    dt = source.dt
    est = control_samples(path.duration, dt)
    if est > MAX_CONTROL_SAMPLES:
        raise ValueError(f"dt: {dt:g} s over the track's {path.duration:.6g} s is {est:.3g} control samples (about "
                         f"{memory_words(est * CONTROL_SAMPLE_BYTES)} of memory); {_sample_cap_words()}")
    if est < 2:
        raise ValueError(f"dt: {dt:g} s is longer than the track ({path.duration:.3g} s, from {path.start:.17g} to "
                         f"{path.end:.17g} s): a reference needs at least two control samples")
    check_start_pose(design, source.options["q0"], margin=source.options["margin"])
    n = int(np.floor(path.duration / dt)) + 1
    t = path.start + np.arange(n) * dt
    true_xy = path.position(t)
    z = None if path.z is None else path.aim_height(t)
    height = target_height if z is None else z
    # The aim angles' rates come from the shaping filter (differences of the aimed angles), so
    # with noisy fixes the filter's velocity estimate enters through the predicted positions.
    vel = None
    if fixes is None:
        xy = true_xy
    else:
        kt = kalman_track(fixes[0], fixes[1], t, **(kalman or {}))
        xy = _blend_fixes(t, kt.position, kt.velocity, np.asarray(fixes[0], dtype=np.float64))
        vel = kt.velocity
    q_aim = aim_angles(xy[:, 0], xy[:, 1], mount_height=mount_height, target_height=height, roll=0.0,
                       vertical="hold")
    if isinstance(roll, str):
        if roll != "schedule":
            raise ValueError(f"roll: expected 'schedule' or a number, got {roll!r}")
        q_aim[:, 0] = roll_schedule(design, q_aim[:, 1], q_aim[:, 2], margin=margin)
    else:
        if not np.isfinite(roll):
            raise ValueError("roll: must be finite")
        q_aim[:, 0] = float(roll)
    los = line_of_sight(xy[:, 0], xy[:, 1], mount_height=mount_height, target_height=height)
    # the roll comes back to the schedule (after a return into reach) at REACH_ROLL_RETURN_RATE, at most the
    # shaping's roll rate: any roll on the way aims exactly, so there is no hurry; never slower than the
    # schedule's own steps (which the limit then never binds: a track always in reach is unchanged)
    own = 1.0 + 1e-9 if q_aim.shape[0] < 2 else 1.01 * float(np.abs(np.diff(q_aim[:, 0])).max())
    slew = float(np.broadcast_to(np.asarray(rate_max, dtype=np.float64), (3,))[0]) * dt
    scale = REACH_TRACK_DT / dt  # the warm search's periods in time (50 ms, 1 s), whatever the rate
    every = {"refine_every": max(1, int(round(REACH_REFINE_EVERY * scale))),
             "global_every": max(1, int(round(REACH_GLOBAL_EVERY * scale)))}
    aim = reach_track(design, los, margin=margin, roll=q_aim[:, 0], angles=q_aim[:, 1:],
                      roll_slew=min(slew, max(REACH_ROLL_RETURN_RATE * dt, own), 1.0),
                      **every)
    if fixes is None:
        truth = aim
    else:  # the true target's reachability (the preferred rolls: the aim's, so most samples cost one check)
        q_true = aim_angles(true_xy[:, 0], true_xy[:, 1], mount_height=mount_height, target_height=height, roll=0.0,
                            vertical="hold")
        truth = reach_track(design, line_of_sight(true_xy[:, 0], true_xy[:, 1], mount_height=mount_height,
                                                  target_height=height),
                            margin=margin, roll=aim.q[:, 0], angles=q_true[:, 1:], **every)
    jump = np.array(aim.jump)
    slews = jump
    antic = np.zeros(t.size, dtype=bool)
    if safe:
        q_target = np.array(aim.q)
        _continuous_yaw(q_target, aim.jump)
        away = ~np.asarray(aim.ok)
        if np.any(away):  # the conventions' exception: wait where the predicted path re-enters the reach
            q_target, antic, leave = _anticipation(design, path, t, xy, vel, away, q_target, height, rate_max,
                                                   accel_max, mount_height, margin)
            slews = jump | leave  # the rates are not smoothed across the slew to the re-entry point
    else:
        q_target = q_aim
        q_target[:, 2] = np.unwrap(q_target[:, 2])
    q_follow = q_target
    if safe and not np.all(aim.ok):
        q_follow = _smooth_boundary(design, q_target, dt, ~np.asarray(aim.ok) & ~antic, slews, margin)
    rate = _boundary_rate(q_follow, dt, ~np.asarray(aim.ok) & ~antic, slews) if safe else None
    if rate is not None and q_follow is not q_target:
        # where the targets are the moving average, their own rate (already as smooth): averaged once more it
        # ran on for 50 ms after the target stopped (at a corner of the reach), pushing the reference past it
        # onto the stroke limits, repaired every other step
        smoothed = np.any(q_follow != q_target, axis=1)
        rate[smoothed] = np.gradient(q_follow, dt, axis=0)[smoothed]
    q, qd, qdd = shape_reference(q_follow, dt, rate_max=rate_max, accel_max=accel_max, q0=q0, design=design,
                                 leg_speed_max=leg_speed_fraction * design.max_speed, safe=safe, margin=margin,
                                 target_rate=rate, free_roll=np.ones(t.size, dtype=bool) if safe else None)
    if safe:  # out of reach, where the boundary point moves faster than the reference can follow: a departure
        along = ~np.asarray(aim.ok) & ~antic
        n_settle = int(round(REACH_SETTLE / dt))  # the turn at an exit (the metrics' settling after it)
        flips = np.diff(np.asarray(aim.ok).astype(np.int8))
        for k in np.flatnonzero(flips < 0) + 1:
            along[k:k + n_settle] = False
        n_meet = int(round(ANTICIPATION_MIN_SLEW / dt))  # the target about to come back (not anticipated)
        for k in np.flatnonzero(flips > 0) + 1:
            along[max(0, k - n_meet):k] = False
        jump |= departures(q, q_follow, los, reach_error_follow(q_follow, q_target, los, aim.error), along)
    # the true target's boundary distance; with exact fixes that of the boundary point the wrist is led to
    reach_error = np.array(truth.error) if fixes is not None else reach_error_follow(q_follow, q_target, los,
                                                                                     truth.error)
    return AimReference(t, q, qd, qdd, true_xy, xy, z, np.array(truth.ok), reach_error, q_follow,
                        jump, source, antic)
