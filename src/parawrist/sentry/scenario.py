"""The sentry scenario (paper §9.2, ``docs/conventions.md``): aim at a target on a track (default: an
intruder walking the Tab. 2 path).

The device is ``paper-optimized`` with the default bodies, hanging inverted
(gravity +z in the base frame) with P at 3 m; it aims at a point 1.5 m above
the ground, starts at (0.01, 0, 0) rad and the full dynamics is the plant.
Variants (:class:`Scenario` fields): a running intruder (``speed=5``), noisy
position fixes (``noise=0.2`` m at ``fix_rate=25`` Hz, filtered by a Kalman
filter), and plant masses and inertias off the controller's model
(``mass_error=+-0.2``).  Any target track (:class:`~parawrist.sentry.track.Track`: waypoints walked at
a speed, or timestamped positions read from a CSV file) replaces Tab. 2 with ``track=``; the mount
height, the aim height and the camera's field of view are options too.  A track may leave the
wrist's reach: the aim reference stays in the safe set (:mod:`parawrist.sentry.reference`), follows
the nearest feasible orientation while the target is out of reach, and the metrics report the time
out of reach, the re-acquisitions and the tracking over the reachable time (:func:`scenario_metrics`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from .._validate import instance_of, seed_value
from ..aiming import line_of_sight, pointing_error
from ..control.controllers import CONTROLLERS, Controller, tuned
from ..control.loop import closed_loop
from ..design import Design, as_design
from ..dynamics.bodies import mass_model
from ..kinematics.inverse import ik
from ..kinematics.jacobian import jacobian_euler
from ..sim.integrate import control_substeps
from ..sim.realism import Realism
from ..tolerances import (
    ACQUIRE_WITHIN,
    ACQUISITION_HOLD,
    CENTRE_CLEARANCE,
    CHATTER_FORCE,
    KALMAN_ACCEL_PSD,
    KALMAN_MAX_ACCEL_PSD,
    KALMAN_MAX_LEAD,
    LIMIT_TOL,
    LOST_LOCK_TOLERANCE,
    MAX_SIM_STEPS,
    MIN_TRACK_PERIODS,
    REACH_ARRIVED,
    REACH_SETTLE,
    SCENARIO_MAX_CONTROL_DT,
    SCENARIO_MAX_FIX_RATE,
    SCENARIO_MAX_HEIGHT,
    SCENARIO_MAX_NOISE,
    SCENARIO_MAX_SPEED,
    STROKE_TOL,
    TIME_STEP_ROUNDING,
)
from ..workspace.metrics import jacobian_measures
from .path import TAB2_PATH_LENGTH, tab2_path
from .reference import (
    CONTROL_SAMPLE_BYTES,
    MAX_CONTROL_SAMPLES,
    AimReference,
    aim_reference,
    check_start_pose,
    control_samples,
    kalman_track,
    memory_words,
    noisy_fixes,
    reference_source,
)
from .track import TURN_ANGLE_DEG, Track

__all__ = ["KalmanOptions", "Scenario", "ScenarioMetrics", "ScenarioRun", "run_scenario", "scenario_metrics", "chatter_fraction", "chatter_steps",
           "sentry_design", "FOV_HALF_ANGLE", "FOV_HALF_ANGLE_DEG", "DEFAULT_BANDWIDTH", "build_reference",
           "check_reference", "MIN_TRACK_PERIODS", "STATUS_OK", "TRACKING_STATUSES", "NOT_ACQUIRED", "LATE_ACQUISITION",
           "LOST_LOCK", "BRANCH_ERROR", "ACQUIRE_WITHIN", "LOST_LOCK_TOLERANCE", "tracking_status", "status_parts",
           "is_abort"]

#: Half field of view of a 30x zoom camera, deg (the default of ``Scenario.fov_deg``).
FOV_HALF_ANGLE_DEG = 1.1
#: Half field of view of a 30x zoom camera, rad (+-1.1 deg).
FOV_HALF_ANGLE = math.radians(FOV_HALF_ANGLE_DEG)
#: Closed-loop bandwidth (rad/s) of each controller family, chosen by
#: :func:`parawrist.sentry.tuning.tune_bandwidth` on the walking scenario over 10-120 rad/s
#: (RMS pointing error after acquisition, mrad, at 10/20/30/40/60/80/100/120 rad/s; "-" = a limit
#: exceeded, or acquisition later than 1 s):
#: pid - 0.12 0.089 0.076 0.065 0.060 0.058 0.060; computed_torque - 0.12 0.088 0.076 0.065 0.060 0.058 0.057;
#: fuzzy_pd 7.4 1.8 0.79 0.44 0.19 0.11 0.077 0.061; fuzzy_smc 7.6 1.8 0.78 0.44 0.19 0.11 0.076 0.061;
#: kinematic (the leg servo scheduled on the pose's reflected inertia, issue 10, with the task-space blend
#: of issue 18; acquires in 0.50-0.59 s) 0.20 0.10 0.078 0.067 0.058 0.054 0.053 0.052 (150 rad/s: 0.051;
#: 10 rad/s misses 1.5 s on a static target at 60 m / 40 deg).  The fixed-gain leg PID it replaces
#: acquired only after about 23 s at every bandwidth (the wrong assembly mode first) and limit-cycled at
#: the Nyquist rate (19 % of the run's steps): 0.41 - 0.21 - 0.064 - 0.054 - (after 23 s only).
# ---------------------------------------------------------------------------- the run's status (issue 18)
#: A good run: it ran to the end, acquired within :data:`ACQUIRE_WITHIN` of the target's first instant in
#: reach (or the target was never in reach long enough to judge), kept the lock while the target was in reach
#: and no branch error was detected.  Every other status names what went wrong.
STATUS_OK = "ok"
#: The target was in reach from some instant on for at least ``ACQUIRE_WITHIN + hold`` s (time enough to
#: acquire within the target), yet the aim never held it in view for the ``hold`` (0.5 s).
NOT_ACQUIRED = "not_acquired"
#: Acquired, but more than :data:`ACQUIRE_WITHIN` s after the target was first in reach.
LATE_ACQUISITION = "late_acquisition"
#: After acquisition, more than :data:`LOST_LOCK_TOLERANCE` s with the target in reach but out of view
#: (``lost_lock_s``, which leaves out the re-acquisitions after returns into reach), or a re-acquisition after a
#: return into reach slower than :data:`ACQUIRE_WITHIN` (``reacquisition_time_s``).
LOST_LOCK = "lost_lock"
#: The estimator's branch monitor detected that the controller's forward kinematics tracked the wrong
#: assembly mode (the closed-loop result's ``branch_error_detected``, when the loop reports it).
BRANCH_ERROR = "branch_error"
#: The tracking failures a run that ran to the end can have, in the order they are joined by ``+`` in a
#: status (``"late_acquisition+lost_lock"``).  A run the simulation aborted has the abort message as its
#: status instead (as before issue 18: what the loop says failed, and when), which none of these is.
TRACKING_STATUSES = (BRANCH_ERROR, NOT_ACQUIRED, LATE_ACQUISITION, LOST_LOCK)


def status_parts(status: str) -> tuple[str, ...]:
    """The parts of a run's status: ``()`` for ``"ok"``, the tracking failures of a ``+``-joined status
    (:data:`TRACKING_STATUSES`), or the abort message alone (``(message,)``)."""
    if status == STATUS_OK:
        return ()
    parts = tuple(status.split("+"))
    return parts if all(p in TRACKING_STATUSES for p in parts) else (status,)


def is_abort(status: str) -> bool:
    """Whether ``status`` is a simulation abort (the run stopped early), not ``"ok"`` nor tracking failures."""
    return status != STATUS_OK and not all(p in TRACKING_STATUSES for p in status.split("+"))


def tracking_status(metrics: Any, *, reach_start_s: float | None, end_s: float, hold: float = ACQUISITION_HOLD,
                    branch_error: bool = False) -> str:
    """The status of a run that ran to the end, from its metrics: ``"ok"`` or the tracking failures that hold,
    joined by ``+`` in the order of :data:`TRACKING_STATUSES`.

    ``metrics`` a mapping with ``acquisition_time_s`` (from the run's start), ``lost_lock_s`` and
    ``reacquisition_time_s`` ; ``reach_start_s`` the time from the run's start at which the target is first in
    reach long enough to be acquired (:func:`acquirable_from`; None: never; then nothing can be acquired and
    the run is ok: the time out of reach says so) ;
    ``end_s`` the run's duration, s ; ``branch_error`` the branch monitor's verdict.
    """
    out = [BRANCH_ERROR] if branch_error else []
    acq = metrics.get("acquisition_time_s")
    if reach_start_s is not None:
        if acq is None:
            if end_s - reach_start_s >= ACQUIRE_WITHIN + hold:
                out.append(NOT_ACQUIRED)
        elif acq - reach_start_s > ACQUIRE_WITHIN + 1e-9:
            out.append(LATE_ACQUISITION)
    reacq = metrics.get("reacquisition_time_s")
    if metrics.get("lost_lock_s", 0.0) > LOST_LOCK_TOLERANCE or (reacq is not None and reacq > ACQUIRE_WITHIN + 1e-9):
        out.append(LOST_LOCK)
    return "+".join(out) if out else STATUS_OK


def acquirable_from(t: npt.ArrayLike, reachable: npt.ArrayLike, hold: float = ACQUISITION_HOLD) -> float | None:
    """s, the time (of ``t`` (n,), s) at which the target first enters a stretch in reach (``reachable``
    (n,) bool) in which it can be acquired: one that lasts at least ``hold`` s (the acquisition's time
    in view), or runs to the end; None if there is none.  A target in reach for less (a circling target
    crossing the reach's edge) cannot be acquired there, so acquisition is judged from the next stretch."""
    t = np.asarray(t, dtype=float)
    r = np.asarray(reachable, dtype=bool)
    if not r.any():
        return None
    edges = np.flatnonzero(np.diff(np.r_[False, r, False].astype(np.int8)))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    for a, b in zip(edges[::2], edges[1::2]):  # stretches r[a:b]
        if b == r.size or t[b - 1] - t[a] + dt >= hold - 1e-9:
            return float(t[a])
    return None


DEFAULT_BANDWIDTH = {"kinematic": 120.0, "pid": 100.0, "fuzzy_pd": 120.0, "fuzzy_smc": 120.0, "computed_torque": 120.0}


def _number(name: str, v: object, *, lo: float | None = None, hi: float | None = None, positive: bool = False,
            unit: str = "") -> float:
    """``v`` as a finite float (not a bool), ``>= lo`` or ``> 0`` if asked, ``<= hi``; else ``ValueError``
    naming ``name``.

    The shared check of the option records' number fields: Python and NumPy numbers alike
    (:func:`_plain_numbers` first turns a record's NumPy scalars into Python numbers).
    """
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v!r}")
    if positive and not v > 0:
        raise ValueError(f"{name}: must be positive, got {v!r} {unit}".rstrip())
    if lo is not None and not v >= lo:
        raise ValueError(f"{name}: must be >= {lo:g}, got {v!r} {unit}".rstrip())
    if hi is not None and not v <= hi:
        raise ValueError(f"{name}: must be <= {hi:g}, got {v!r} {unit}".rstrip())
    return float(v)


def _plain_numbers(record: Any) -> None:
    """Replace, in place, the NumPy scalars of a frozen record's fields (and of a sequence ``q0``) by Python
    numbers (:func:`_plain`: ``np.int64(3)`` -> 3, ``np.float32(0.001)`` -> 0.001), so that they pass the
    checks as Python numbers do, compare and hash like them and summarise as plain JSON.
    A NumPy bool becomes a bool (refused by the checks, as a bool is); other values are left as they are."""
    for f in fields(record):
        v = getattr(record, f.name)
        if isinstance(v, np.generic):
            object.__setattr__(record, f.name, _plain(v))
        elif f.name == "q0" and isinstance(v, (list, tuple, np.ndarray)) and _flat(v) and (
                not isinstance(v, tuple) or any(isinstance(x, np.generic) for x in v)):
            object.__setattr__(record, f.name, tuple(_plain(x) if isinstance(x, np.generic) else x for x in v))


def _plain(v: np.generic) -> Any:
    """A NumPy scalar as a Python one: a float narrower than float64 by its shortest decimal form (the number it
    was typed as: ``np.float32(0.001)`` -> 0.001, not 0.0010000000474974513, so that it is a whole multiple of
    the same period in float64), any other by its exact value (``.item()``)."""
    if isinstance(v, np.floating):
        if v.dtype.itemsize < 8 and np.isfinite(v):
            return float(np.format_float_positional(v, unique=True, trim="-"))
        return float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v.item()


def _flat(v: Any) -> bool:
    try:
        return np.ndim(v) == 1
    except (TypeError, ValueError):  # ragged
        return False


def _through_centre(track: Track, mount_height: float, target_height: float) -> str | None:
    """Where the aim point of ``track`` passes through the rotation centre P (within :data:`CENTRE_CLEARANCE`),
    in words naming the row (counted from 1 after the header, with its time) or the segment between two rows;
    None if it never does.

    The aim point is the row's ground position at its height ``z`` (the track's, else ``target_height``);
    P is ``mount_height`` m above the ground's origin.  Only there is a target no direction at all: straight
    below (or above) the mount it is merely out of reach (the reference holds the nearest feasible aim).
    """
    h = np.full(track.t.size, float(target_height)) if track.z is None else np.asarray(track.z, dtype=np.float64)
    v = np.column_stack([np.asarray(track.points, dtype=np.float64), h - float(mount_height)])
    at = np.flatnonzero(np.linalg.norm(v, axis=1) <= CENTRE_CLEARANCE)
    where = None
    if at.size:
        k = int(at[0])
        where = f"data row {k + 1} (t = {track.t[k]:.17g} s)"
    else:
        a, d = v[:-1], np.diff(v, axis=0)
        dd = np.einsum("ij,ij->i", d, d)
        u = np.clip(-np.einsum("ij,ij->i", a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        near = np.flatnonzero(np.linalg.norm(a + u[:, None] * d, axis=1) <= CENTRE_CLEARANCE)
        if near.size:
            k = int(near[0])
            where = f"the segment from data row {k + 1} (t = {track.t[k]:.17g} s) to data row {k + 2}"
    if where is None:
        return None
    return (f"{where} puts the aim point at the rotation centre P (ground position (0, 0), aim height = the mount "
            f"height {mount_height:g} m): a line of sight needs a target away from P (data rows counted from 1 "
            f"after the header)")


def sentry_design() -> Design:
    """``paper-optimized`` hanging inverted: gravity +9.81 m/s^2 along the base z axis."""
    return Design.preset("paper-optimized", gravity=(0.0, 0.0, 9.81))


@dataclass(frozen=True)
class KalmanOptions:
    """The target filter of a scenario: measurement noise ``sigma`` (m; None = the scenario's fix
    noise), white-acceleration density ``accel_psd`` (m^2/s^3) and prediction ``lead`` (s)."""

    sigma: float | None = None
    accel_psd: float = KALMAN_ACCEL_PSD
    lead: float = 0.0

    def __post_init__(self) -> None:
        _plain_numbers(self)
        for name, hi, unit in (("sigma", SCENARIO_MAX_NOISE, "m"), ("accel_psd", KALMAN_MAX_ACCEL_PSD, "m^2/s^3"),
                               ("lead", KALMAN_MAX_LEAD, "s")):
            if not (name == "sigma" and self.sigma is None):
                _number(name, getattr(self, name), lo=0.0, hi=hi, unit=unit)


@dataclass(frozen=True)
class Scenario:
    """One sentry scenario.

    speed : m/s, the intruder's on Tab. 2 (1.4 walking, 5 running; only without ``track``) ;
    noise : m (0 = perfect fixes at every control step) ;
    fix_rate : Hz ; mass_error : relative error of the plant's masses and inertias against the
    controller's model (the plant is ``mass_model(design).scaled(1 + mass_error)``) ;
    roll : "schedule" or a constant (rad; the paper's 0.01) ; control_dt, physics_dt : s ;
    mount_height : m, P above the ground ; target_height : m, the aim point above the ground (for a
    track without ``z``; a track's ``z`` is its own) ; q0 : (3,) rad, the initial orientation ;
    kalman : KalmanOptions of the target filter ; seed : noise seed ;
    track : the target's :class:`~parawrist.sentry.track.Track` (None: Tab. 2 at ``speed``); the run
    starts at its first time and ends at its last ;
    fov_deg : deg, the camera's half field of view (acquisition and the in-view fractions) ;
    turn_angle_deg : deg, a heading change above this is a turn of the track (the turn metrics;
    ``CONVENTIONS.md``: 20; 0 takes every heading change, which on Tab. 2 is its points 2-11) ;
    realism : sensing and actuation options joined by ``+`` (:class:`~parawrist.sim.realism.Realism`:
    ``"encoders"``, ``"friction"``, ``"latency"``, ``"gyro"``; ``""`` the ideal loop), the encoder noise
    seeded by ``seed``; or a :class:`~parawrist.sim.realism.Realism` itself (a stronger device, e.g.
    ``Realism.parse("encoders+friction+latency", noise_scale=10, friction_scale=3)``), used as it
    is: its encoder noise is seeded by its own ``Realism.seed``, not by ``seed`` (which still seeds
    the target fixes' noise).
    """

    speed: float = 1.4
    noise: float = 0.0
    fix_rate: float = 25.0
    mass_error: float = 0.0
    roll: str | float = "schedule"
    control_dt: float = 1e-3
    physics_dt: float = 1e-3
    mount_height: float = 3.0
    target_height: float = 1.5
    q0: tuple = (0.01, 0.0, 0.0)
    kalman: KalmanOptions = KalmanOptions()
    seed: int = 0
    track: Track | None = None
    fov_deg: float = FOV_HALF_ANGLE_DEG
    turn_angle_deg: float = TURN_ANGLE_DEG
    realism: str | Realism = ""

    @property
    def loop_realism(self) -> Realism:
        """The closed loop's :class:`~parawrist.sim.realism.Realism`: of the spec ``realism``, seeded by
        ``seed``, or ``realism`` itself when it is one (with its own seed)."""
        if isinstance(self.realism, Realism):
            return self.realism
        return Realism.parse(self.realism, seed=self.seed)

    @property
    def target_track(self) -> Track:
        """The target's track: ``track``, or Tab. 2 walked at ``speed`` from t = 0."""
        return tab2_path(self.speed) if self.track is None else self.track

    @property
    def fov(self) -> float:
        """The camera's half field of view, rad."""
        return math.radians(self.fov_deg)

    def __post_init__(self) -> None:
        _plain_numbers(self)
        _number("control_dt", self.control_dt, positive=True, hi=SCENARIO_MAX_CONTROL_DT, unit="s")
        _number("physics_dt", self.physics_dt, positive=True, hi=SCENARIO_MAX_CONTROL_DT, unit="s")
        for name in ("mount_height", "target_height"):
            _number(name, getattr(self, name), positive=True, hi=SCENARIO_MAX_HEIGHT, unit="m")
        speed = _number("speed", self.speed, positive=True, hi=SCENARIO_MAX_SPEED, unit="m/s")
        _number("noise", self.noise, lo=0.0, hi=SCENARIO_MAX_NOISE, unit="m")
        _number("fix_rate", self.fix_rate, positive=True, hi=SCENARIO_MAX_FIX_RATE, unit="Hz")
        if not -0.9 < _number("mass_error", self.mass_error) < 10:
            raise ValueError(f"mass_error: must lie in (-0.9, 10), got {self.mass_error!r}")
        if not (isinstance(self.roll, str) and self.roll == "schedule"):
            if isinstance(self.roll, str):
                raise ValueError(f"roll: expected 'schedule' or a finite angle in rad, got {self.roll!r}")
            _number("roll", self.roll, lo=-math.pi, hi=math.pi, unit="rad")
        try:
            q0 = np.asarray(self.q0, dtype=np.float64) if np.ndim(self.q0) == 1 else np.zeros(0)
        except (TypeError, ValueError):
            q0 = np.zeros(0)
        if isinstance(self.q0, (str, bytes)) or q0.shape != (3,) or not np.all(np.abs(q0) <= math.pi) \
                or any(isinstance(x, (bool, np.bool_)) for x in self.q0):
            raise ValueError(f"q0: expected three finite angles within [-pi, pi] rad, got {self.q0!r}")
        if not isinstance(self.kalman, KalmanOptions):
            raise ValueError(f"kalman: expected KalmanOptions, got {type(self.kalman).__name__}")
        seed_value(self.seed)
        if not isinstance(self.realism, (str, Realism)):
            raise ValueError(f"realism: expected options joined by '+' or a parawrist.sim.realism.Realism, got "
                             f"{type(self.realism).__name__}")
        if isinstance(self.realism, str):
            Realism.parse(self.realism)
        if not 0 < _number("fov_deg", self.fov_deg) <= 90:
            raise ValueError(f"fov_deg: the half field of view must lie in (0, 90] deg, got {self.fov_deg!r}")
        if not 0 <= _number("turn_angle_deg", self.turn_angle_deg) < 180:
            raise ValueError(f"turn_angle_deg: must lie in [0, 180) deg, got {self.turn_angle_deg!r}")
        if self.track is not None:
            if not isinstance(self.track, Track):
                raise ValueError(f"track: expected a Track (parawrist.sentry.track), got {type(self.track).__name__}")
            if speed != Scenario.speed:
                raise ValueError(f"speed: sets the speed on Tab. 2 only; a track's own times set its speed "
                                 f"(got speed={speed!r} with track={self.track!r})")
            if self.track.z is not None and self.target_height != Scenario.target_height:
                raise ValueError(f"target_height: the track gives the aim height (its z); got target_height="
                                 f"{self.target_height!r} as well")
            at_p = _through_centre(self.track, self.mount_height, self.target_height)
            if at_p is not None:
                raise ValueError(f"track: {at_p}")
        n_sub = control_substeps(self.control_dt, self.physics_dt)
        duration = TAB2_PATH_LENGTH / speed if self.track is None else self.track.duration
        what = (f"path {TAB2_PATH_LENGTH:.1f} m at {speed:g} m/s" if self.track is None
                else f"track of {duration:.6g} s")
        names = "speed, control_dt" if self.track is None else "track, control_dt"
        least = max(ACQUISITION_HOLD, MIN_TRACK_PERIODS * self.control_dt)
        if not duration >= least:
            short = ("control_dt" if duration >= ACQUISITION_HOLD else "track" if self.track is not None
                     else "speed")
            span = (f"the track spans only {duration:.3g} s" if self.track is not None else
                    f"the {what} takes only {duration:.3g} s")
            raise ValueError(f"{short}: {span} (from {self.target_track.start!r} to {self.target_track.end!r} s); "
                             f"a sentry track must span at least {least:g} s (the longer of {MIN_TRACK_PERIODS} "
                             f"control periods of {self.control_dt:g} s and the {ACQUISITION_HOLD:g} s the aim must "
                             f"stay on the target to acquire it; the tracking metrics start after that)")
        steps = duration / self.control_dt * n_sub
        if steps > MAX_SIM_STEPS:
            raise ValueError(f"physics_dt: the run would take {steps:.3g} physics steps ({what}), "
                             f"more than {MAX_SIM_STEPS:g}")
        samples = control_samples(duration, self.control_dt)
        if samples > MAX_CONTROL_SAMPLES:
            raise ValueError(f"{names}: the {what} at control_dt {self.control_dt:g} s is {samples:.3g} control "
                             f"samples (about {memory_words(samples * CONTROL_SAMPLE_BYTES)} of memory); at most "
                             f"{MAX_CONTROL_SAMPLES:.3g} ({MAX_CONTROL_SAMPLES * 1e-3 / 3600:.2g} h at 1 kHz, about "
                             f"{memory_words(MAX_CONTROL_SAMPLES * CONTROL_SAMPLE_BYTES)})")

    def summary(self) -> dict[str, Any]:
        """The scenario's fields as plain JSON values (tuples as lists; ``track``: None for Tab. 2, else
        :meth:`Track.summary`)."""
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(replace(self, track=None)).items()}
        out["track"] = None if self.track is None else self.track.summary()
        return out


@dataclass(frozen=True, eq=False)
class ScenarioMetrics(dict):
    """The metrics of one run (:func:`scenario_metrics`), frozen.

    Serialises with :meth:`to_dict` to the JSON keys of the field names (in this order) and reads
    like a read-only mapping (``m["rms_pointing_error_mrad"]``, ``keys()``, ``items()``, ``get``,
    ``in``): it is a ``dict`` whose mutators raise ``TypeError``, so JSON writers take it as is.
    ``None`` means "not defined for this run" (e.g. no acquisition).
    """

    acquisition_time_s: float | None
    reacquisition_time_s: float | None
    rms_pointing_error_deg: float | None
    rms_pointing_error_mrad: float | None
    max_pointing_error_deg: float | None
    rms_error_at_turns_mrad: float | None
    max_error_at_turns_deg: float | None
    fov_fraction: float
    fov_fraction_after_acquisition: float
    out_of_reach_s: float
    out_of_reach_error_gap_deg: float | None
    lost_lock_s: float
    longest_lost_lock_s: float
    peak_leg_force_N: float
    peak_command_N: float
    peak_leg_speed_m_s: float
    saturated_fraction: float
    chatter_fraction: float
    chatter_fraction_run: float
    force_limit_respected: bool
    speed_limit_respected: bool
    stroke_respected: bool
    worst_condition_number: float | None
    worst_condition_number_after_acquisition: float | None
    rms_euler_error_deg: tuple[float, float, float]
    rms_leg_error_mm: tuple[float, float, float]
    duration_s: float
    status: str = "ok"
    out_of_reach_fraction: float = 0.0
    rejected_fixes: int | None = None

    def __post_init__(self) -> None:
        dict.update(self, self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        """A plain dict, JSON-ready (the two per-axis tuples as lists)."""
        return {f.name: (list(v) if isinstance(v, tuple) else v) for f in fields(self) for v in [getattr(self, f.name)]}

    def __eq__(self, other: object) -> bool:
        return dict.__eq__(self, other)

    __hash__ = None

    def __reduce__(self):
        return type(self), tuple(getattr(self, f.name) for f in fields(self))

    def _read_only(self, *args, **kwargs):
        raise TypeError("ScenarioMetrics is read-only")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = __ior__ = _read_only


@dataclass(frozen=True)
class ScenarioRun:
    """One controller on one scenario, sampled at the control instants of the reference (SI units).

    ``n`` samples (the reference's, fewer if the run failed): ``t`` (n,) s ; ``q``, ``qd`` (n, 3) rad,
    rad/s, the state at each instant ; ``command`` (n, 3) N, the leg forces commanded from that instant
    to the next ; ``tau`` (n, 3) N, the mean applied force over that period ; ``legs`` (n, 3) m ;
    ``leg_speed`` (n, 3) m/s ; ``saturated`` (n,) ; ``reference`` : AimReference ;
    ``pointing_error`` (n,) rad ; ``metrics`` : ScenarioMetrics ; ``status`` : ``"ok"`` or why it failed (the
    simulation's abort message, or the tracking failures of :func:`tracking_status` joined by ``+``) ;
    ``track`` : the target's Track (its turns date the turn metrics), or None ;
    ``final_legs`` (3,) m : the leg lengths of the state where the run ended (after the last command;
    the state a failed run stopped at), or None.
    """

    controller: str
    t: npt.NDArray[np.float64]
    q: npt.NDArray[np.float64]
    qd: npt.NDArray[np.float64]
    command: npt.NDArray[np.float64]
    tau: npt.NDArray[np.float64]
    legs: npt.NDArray[np.float64]
    leg_speed: npt.NDArray[np.float64]
    saturated: npt.NDArray[np.bool_]
    reference: AimReference
    pointing_error: npt.NDArray[np.float64]
    metrics: ScenarioMetrics | None
    status: str
    track: Track | None = None
    final_legs: npt.NDArray[np.float64] | None = None


def _reference_call(scenario: Scenario) -> tuple[Track, float, dict[str, Any]]:
    """The track, control period and options :func:`build_reference` hands :func:`aim_reference` for ``scenario``."""
    path = scenario.target_track
    fixes = None
    if scenario.noise > 0:
        fixes = noisy_fixes(path, rate=scenario.fix_rate, sigma=scenario.noise, seed=scenario.seed)
    k = scenario.kalman
    kal = {"sigma": max(scenario.noise, 1e-3) if k.sigma is None else k.sigma, "accel_psd": k.accel_psd,
           "lead": k.lead}
    return path, scenario.control_dt, {"roll": scenario.roll, "fixes": fixes, "kalman": kal,
                                       "mount_height": scenario.mount_height,
                                       "target_height": scenario.target_height, "q0": scenario.q0}


def build_reference(design: Design, scenario: Scenario) -> AimReference:
    """The aim reference of a scenario (its track, target fixes, Kalman filter, roll, shaping).

    Raises
    ------
    TypeError
        ``design`` not a Design or ``scenario`` not a Scenario.
    parawrist.errors.UnreachableError
        The sentry cannot start at ``scenario.q0`` on ``design`` (:func:`~parawrist.sentry.reference.check_start_pose`).
    """
    as_design(design)
    instance_of("scenario", scenario, Scenario)
    path, dt, kw = _reference_call(scenario)
    return aim_reference(design, path, dt, **kw)


def _reference_type(reference: Any) -> None:
    if not isinstance(reference, AimReference):
        raise TypeError(f"reference: expected an AimReference (build_reference(design, scenario)), got "
                        f"{type(reference).__name__}")


def check_reference(design: Design, scenario: Scenario, reference: AimReference) -> None:
    """Raise ``ValueError`` naming what differs if ``reference`` is not the reference of ``scenario`` on ``design``.

    A reference built by :func:`aim_reference` carries its :class:`~parawrist.sentry.reference.ReferenceSource`:
    its track (times, positions, heights), control period, design (but its name), target fixes and every
    other option must be the scenario's (what :func:`build_reference` would use).  A reference made by hand
    (no source) must have the scenario's control instants: as many samples, from the track's first time,
    one control period apart.
    """
    _reference_type(reference)
    path, dt, kw = _reference_call(scenario)
    fix = ", ".join(f"{k}={getattr(scenario, k)!r}" for k in ("control_dt", "noise", "fix_rate", "seed"))
    if reference.source is not None:
        diff = reference.source.mismatch(reference_source(design, path, dt, **kw), "the scenario's")
        if diff is not None:
            raise ValueError(f"reference: built for another scenario: {diff}; build it with "
                             f"build_reference(design, scenario) ({fix})")
        return
    t = np.asarray(reference.t, dtype=np.float64)
    n = int(control_samples(path.duration, dt))
    tol = 1e-3 * dt + 4.0 * float(np.spacing(abs(path.start) + path.duration))
    if t.ndim != 1 or t.size != n or abs(t[0] - path.start) > tol or abs(t[-1] - (path.start + (n - 1) * dt)) > tol:
        have = (f"{t.size} samples from {t[0]:.17g} to {t[-1]:.17g} s" if t.ndim == 1 and t.size
                else f"times of shape {t.shape}")
        raise ValueError(f"reference: {have}, not the scenario's {n} control instants every {dt:g} s from "
                         f"{path.start:.17g} s (its track's first time); build the scenario's with "
                         f"build_reference(design, scenario)")


def run_scenario(controller: Controller | str, scenario: Scenario = Scenario(), *, design: Design | None = None,
                 reference: AimReference | None = None) -> ScenarioRun:
    """Simulate one controller on a scenario (compiled closed loop, full dynamics as the plant).

    Parameters
    ----------
    controller : a controller value (``parawrist.control``) or a family name, tuned at
        :data:`DEFAULT_BANDWIDTH` by :func:`parawrist.control.tuned`.
    scenario : Scenario
    design : Design, optional
        Default :func:`sentry_design`.
    reference : AimReference, optional
        Reuse a precomputed reference: the scenario's own (:func:`build_reference`; it depends on the
        scenario's track, control period, fixes, roll, heights and start, not on the plant, the field of
        view or the realism), checked by :func:`check_reference`.

    Returns
    -------
    ScenarioRun
        Its ``status`` (and its metrics' ``status``) is ``"ok"`` for a good run; else the simulation's abort
        message (the run stopped early), or, for a run that ran to the end, the tracking failures of
        :func:`tracking_status` joined by ``+`` in the order of :data:`TRACKING_STATUSES`: ``branch_error``
        (the closed loop's ``branch_error_detected``), ``not_acquired``, ``late_acquisition`` (more than
        :data:`ACQUIRE_WITHIN` s after the target was first in reach), ``lost_lock`` (more than
        :data:`LOST_LOCK_TOLERANCE` s of lost lock, or a re-acquisition after a return into reach slower than
        :data:`ACQUIRE_WITHIN`).  A target never in reach is no failure (``out_of_reach_s`` says so).

    Raises
    ------
    TypeError
        ``controller``, ``scenario``, ``design`` or ``reference`` of the wrong kind, before any work.
    ValueError
        An unknown controller name; a reference of another track, design, control period, ... (naming what
        differs).
    parawrist.errors.UnreachableError
        The sentry cannot start at ``scenario.q0`` on ``design``
        (:func:`~parawrist.sentry.reference.check_start_pose`), before any work.
    """
    if not isinstance(controller, (str, Controller)):
        raise TypeError(f"controller: expected a controller name ({', '.join(CONTROLLERS)}) or a controller of "
                        f"parawrist.control, got {type(controller).__name__}")
    instance_of("scenario", scenario, Scenario)
    if reference is not None:
        _reference_type(reference)
    design = sentry_design() if design is None else as_design(design)
    if isinstance(controller, str) and controller not in CONTROLLERS:
        raise ValueError(f"controller: unknown {controller!r}; choose one of {CONTROLLERS}")
    check_start_pose(design, scenario.q0)
    if reference is not None:
        check_reference(design, scenario, reference)
    if isinstance(controller, str):
        controller = tuned(controller, design, DEFAULT_BANDWIDTH[controller])
    ref = build_reference(design, scenario) if reference is None else reference
    plant = mass_model(design).scaled(1.0 + scenario.mass_error)
    res = closed_loop(design, controller, ref.q, ref.qd, ref.qdd, q0=scenario.q0, qd0=np.zeros(3),
                      control_dt=scenario.control_dt, physics_dt=scenario.physics_dt, plant=plant,
                      realism=scenario.loop_realism)
    n = res.n_periods  # the states at the reference's instants (the final state has no reference sample)
    q, qd, legs = res.q[:n], res.qd[:n], res.legs[:n]
    status = STATUS_OK if res.success else res.message
    if n < ref.t.size:  # keep the run up to the failure: the report shows it
        ref = ref.head(n)
    height = scenario.target_height if ref.target_z is None else ref.target_z
    perr = pointing_error(q, line_of_sight(ref.target_xy[:, 0], ref.target_xy[:, 1], mount_height=scenario.mount_height,
                                           target_height=height)) \
        if n else np.zeros(0)
    leg_speed = np.einsum("nij,nj->ni", jacobian_euler(design, q), qd) if n else np.zeros((0, 3))
    run = ScenarioRun(controller=controller.name, t=ref.t, q=q, qd=qd, command=res.command, tau=res.tau, legs=legs,
                      leg_speed=leg_speed, saturated=res.saturated, reference=ref, pointing_error=perr, metrics=None,
                      status=status, track=scenario.target_track, final_legs=np.array(res.legs[-1]) if res.legs.size
                      else None)
    turns = run.track.turns(scenario.turn_angle_deg) if run.track is not None else None
    metrics = scenario_metrics(design, run, fov=scenario.fov, turns=turns, status=status)
    if res.success:  # ran to the end: did it acquire, keep the lock, stay on its branch? (issue 18)
        start = acquirable_from(ref.t, ref.reachable)
        status = tracking_status(metrics, reach_start_s=None if start is None else float(start - ref.t[0]),
                                 end_s=metrics["duration_s"],
                                 branch_error=bool(getattr(res, "branch_error_detected", False)))
    _, _, kw = _reference_call(scenario)
    rejected = None
    if kw["fixes"] is not None:  # the fixes the target filter's innovation gate refused
        fix_t, fix_xy = kw["fixes"]
        rejected = kalman_track(fix_t, fix_xy, fix_t[-1:], **kw["kalman"]).rejected_fixes
    metrics = replace(metrics, status=status, rejected_fixes=rejected)
    return replace(run, metrics=metrics, status=status)


def _acquisition_index(e: np.ndarray, threshold: float, need: int):
    run_len = 0
    for k in range(e.size):
        run_len = run_len + 1 if e[k] < threshold else 0
        if run_len >= need:
            return k - need + 1
    return None


def chatter_steps(command: npt.ArrayLike, threshold: float = CHATTER_FORCE) -> npt.NDArray[np.bool_]:
    """(n,) bool: the control steps at which some leg's command reverses its change by more than ``threshold``
    N, ``(tau_k - tau_k-1)(tau_k-1 - tau_k-2) < 0`` and ``|tau_k - tau_k-1| > threshold`` (the steps that
    :func:`chatter_fraction` counts; steps 0 and 1 are False).

    ``command`` (n, 3) N, one row per control period.
    """
    tau = np.asarray(command, dtype=np.float64)
    out = np.zeros(tau.shape[0] if tau.ndim else 0, dtype=bool)
    if tau.ndim == 2 and tau.shape[0] >= 3:
        d = np.diff(tau, axis=0)
        out[2:] = np.any((d[1:] * d[:-1] < 0.0) & (np.abs(d[1:]) > threshold), axis=1)
    return out


def chatter_fraction(command: npt.ArrayLike, start: int = 0, *, threshold: float = CHATTER_FORCE) -> float:
    """Fraction of control steps from ``start`` at which some leg's command reverses its change.

    Step k chatters when, for some leg, ``(tau_k - tau_k-1) (tau_k-1 - tau_k-2) < 0`` and the
    reversing change ``|tau_k - tau_k-1|`` exceeds ``threshold`` N (docs/conventions.md). ``command``
    (n, 3) N, one row per control period; the fraction is over the steps k >= max(start, 2) (0.0 when
    there are none). A controller chatters when it exceeds :data:`~parawrist.tolerances.CHATTER_LIMIT`.
    """
    rev = chatter_steps(command, threshold)[max(int(start), 2):]
    return float(rev.mean()) if rev.size else 0.0


def scenario_metrics(design: Design, run: ScenarioRun, *, fov: float = FOV_HALF_ANGLE, hold: float = ACQUISITION_HOLD,
                     turn_window: float = 1.0, turns: npt.ArrayLike | None = None,
                     status: str = "ok", settle: float = REACH_SETTLE) -> ScenarioMetrics:
    """Metrics of one run (SI; angles also in degrees or mrad where the key says so).

    * acquisition time: from the run's start, the first instant at which the pointing error
      enters the camera's field of view (``fov`` rad, default 1.1 deg, the half-angle of a 30x
      zoom) and stays inside it for ``hold`` s;
    * tracking (after acquisition, over the time the target is reachable, ``run.reference.reachable``):
      RMS and maximum pointing error from the end of that hold window on; the fraction of time inside
      the field of view, over the whole run (every sample) and after acquisition (reachable samples);
      RMS and maximum within ``turn_window`` s of each of the track's turns: ``turns`` (s), default
      ``run.track.turns()`` (the heading changes of more than 20 deg), none without a track;
    * reachability (``CONVENTIONS.md``, "Reachability and the safe set"): ``out_of_reach_s``, the time
      the true target is out of the wrist's reach (the control periods that start at a sample not
      reachable: every sample but the last, which ends the run, holds for one period; at most
      ``duration_s``, as ``lost_lock_s`` and ``longest_lost_lock_s`` are);
      ``reacquisition_time_s``, the worst, over the target's returns into reach, of the time from the
      return to the start of the first window of ``hold`` s with the pointing error inside the field of
      view (as the acquisition time; a return the run ends before re-acquiring counts with the time to
      the run's end); None if the target never leaves the reach or never returns;
      ``out_of_reach_error_gap_deg``, the largest ``|pointing error - reach_error|`` (deg; the
      reference's ``reach_error`` is the least error of a safe aim that follows the boundary) over the
      samples out of reach after the acquisition, excluding the first ``settle`` s (0.5) after each exit
      from the reach: there the aim must stop following the target and turn along the boundary at
      once, a kink of the reference that the shaping and the controller absorb in ~0.1-0.3 s; and
      excluding each jump of the nearest boundary point (``run.reference.aim_jump``, e.g. a target
      passing behind the mount) until the shaped reference has arrived there (within 1e-3 rad of
      ``aim_q``) and ``settle`` s more: a slew across the reach; None without such samples;
      ``lost_lock_s`` and ``longest_lost_lock_s``, the total and the longest stretch of time after the
      acquisition with the target in reach but the pointing error outside the field of view, other
      than the re-acquisitions after returns into reach (the aim's arc of feasible rolls vanished and
      the reference goes round to another part of the reach, or a controller lost the target);
    * effort: peak applied leg force (N) and leg speed (m/s), whether the actuator
      limits were respected, the fraction of saturated commands; ``stroke_respected``: every leg
      within its stroke (to ``STROKE_TOL``) at every sample and at the state the run ended in
      (``run.final_legs``);
    * chatter (:func:`chatter_fraction`): the fraction of control steps after acquisition at which
      a leg's command reverses its change by more than 5 N (``chatter_fraction``, the conventions'
      measure; from the start when the target is never acquired), and the same over the whole run
      (``chatter_fraction_run``: a limit cycle during the first slew shows there);
    * conditioning: the worst Jacobian condition number met (``1 / inverse
      condition``), over the run and after acquisition;
    * the paper's plots: RMS Euler-angle errors (deg) and leg-length errors (mm)
      against the reference;
    * ``status``: ``"ok"`` or why the run failed (passed through; :func:`run_scenario` replaces ``"ok"`` by
      the tracking failures of :func:`tracking_status` where they hold);
    * ``out_of_reach_fraction``: ``out_of_reach_s`` over the run's duration (0 for a run of one sample);
    * ``rejected_fixes``: None here; :func:`run_scenario` sets the count of target fixes the Kalman filter's
      innovation gate refused (:func:`~parawrist.sentry.reference.kalman_track`), None with exact fixes.
    """
    t, e = run.t, run.pointing_error
    dt = t[1] - t[0] if t.size > 1 else 1.0
    if t.size > 2:  # times far from 0 (epoch times): their rounding distorts the first step, take the mean one
        mean = (t[-1] - t[0]) / (t.size - 1)
        if abs(dt - mean) > TIME_STEP_ROUNDING * mean:
            dt = mean
    need = max(1, int(round(hold / dt)))
    inside = e < fov
    acq = _acquisition_index(e, fov, need)
    start = acq + need if acq is not None else e.size
    ref = run.reference
    reach = np.asarray(ref.reachable[:e.size], dtype=bool)
    ea = e[start:][reach[start:]]
    # reachability: the returns into reach and the re-acquisitions after them
    flips = np.diff(reach.astype(np.int8))
    exits, returns = np.flatnonzero(flips < 0) + 1, np.flatnonzero(flips > 0) + 1
    reacq = None
    if exits.size and returns.size:
        ok = inside.astype(np.int64)
        win = np.convolve(ok, np.ones(need, dtype=np.int64), mode="valid") == need  # win[j]: e[j:j+need] in view
        good = np.flatnonzero(win)
        worst = 0.0
        for r in returns:
            j = np.searchsorted(good, r)
            worst = max(worst, float(t[good[j]] - t[r]) if j < good.size else float(t[-1] - t[r]))
        reacq = worst
    # lost lock: after acquisition, the target in reach but out of view, other than while re-acquiring
    # after a return into reach (e.g. the aim's arc of feasible rolls vanished: the reference goes round)
    lost = reach & ~inside
    lost[:start] = False
    if returns.size:
        ok_in = inside.astype(np.int64)
        win_in = np.convolve(ok_in, np.ones(need, dtype=np.int64), mode="valid") == need
        good_in = np.flatnonzero(win_in)
        for r in returns:
            j = np.searchsorted(good_in, r)
            lost[r:good_in[j] if j < good_in.size else e.size] = False
    # the time metrics count sample-and-hold intervals: sample k stands for [t_k, t_k+1), the last sample
    # (the run's end) for none, so that none exceeds the run's duration t[-1] - t[0] (which bounds them
    # too: k dt may round above it when dt is t[1] - t[0] of times far from 0)
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    held = slice(0, max(t.size - 1, 0))
    lost_runs = np.diff(np.concatenate([[0], lost[held].astype(np.int8), [0]]))
    run_len = np.flatnonzero(lost_runs < 0) - np.flatnonzero(lost_runs > 0)
    out = ~reach & ~np.asarray(ref.anticipating[:e.size], dtype=bool)  # waiting at a predicted re-entry
    out[:start] = False
    n_settle = int(round(settle / dt))
    for k in exits:
        out[k:k + n_settle] = False
    lag = np.abs(ref.aim_q[:e.size] - ref.q[:e.size]).max(axis=1) if e.size else np.zeros(0)
    arrived = np.flatnonzero(lag < REACH_ARRIVED)
    for k in np.flatnonzero(ref.aim_jump[:e.size]):  # the slew to the new point, then the settling
        j = np.searchsorted(arrived, k)
        end = arrived[j] if j < arrived.size else e.size
        out[k:end + n_settle] = False
    gap = np.abs(e[out] - ref.reach_error[:e.size][out])
    legs = run.legs if run.final_legs is None else np.vstack([run.legs.reshape(-1, 3), run.final_legs])
    lo, hi = design.stroke
    ic = jacobian_measures(design, run.q)[1] if run.q.size else np.zeros(0)
    q_err = run.reference.q - run.q
    leg_err = ik(design, run.reference.q) - run.legs
    # the turns: the track's own heading changes
    if turns is None:
        turns = run.track.turns() if run.track is not None else np.zeros(0)
    tw = np.asarray(turns, dtype=np.float64).reshape(-1)
    near = np.zeros(e.size, dtype=bool)
    for tk in tw:
        near |= np.abs(t - tk) <= turn_window
    near[:start] = False
    near &= reach
    et = e[near]

    def fl(x):
        return float(x) if x is not None else None

    return ScenarioMetrics(
        acquisition_time_s=fl(t[acq] - t[0]) if acq is not None else None,
        reacquisition_time_s=reacq,
        rms_pointing_error_deg=fl(np.degrees(np.sqrt(np.mean(ea**2)))) if ea.size else None,
        rms_pointing_error_mrad=fl(1e3 * np.sqrt(np.mean(ea**2))) if ea.size else None,
        max_pointing_error_deg=fl(np.degrees(ea.max())) if ea.size else None,
        rms_error_at_turns_mrad=fl(1e3 * np.sqrt(np.mean(et**2))) if et.size else None,
        max_error_at_turns_deg=fl(np.degrees(et.max())) if et.size else None,
        fov_fraction=float(inside.mean()) if e.size else 0.0,
        fov_fraction_after_acquisition=float(np.mean(ea < fov)) if ea.size else 0.0,
        out_of_reach_s=min(float(np.count_nonzero(~reach[held]) * dt), span) if t.size > 1 else 0.0,
        out_of_reach_error_gap_deg=fl(np.degrees(gap.max())) if gap.size else None,
        lost_lock_s=min(float(np.count_nonzero(lost[held]) * dt), span) if t.size > 1 else 0.0,
        longest_lost_lock_s=min(float(run_len.max() * dt), span) if run_len.size and t.size > 1 else 0.0,
        peak_leg_force_N=float(np.abs(run.tau).max()) if run.tau.size else 0.0,
        peak_command_N=float(np.abs(run.command).max()) if run.command.size else 0.0,
        peak_leg_speed_m_s=float(np.abs(run.leg_speed).max()) if run.leg_speed.size else 0.0,
        saturated_fraction=float(run.saturated.mean()) if run.saturated.size else 0.0,
        chatter_fraction=chatter_fraction(run.command, start if acq is not None else 0),
        chatter_fraction_run=chatter_fraction(run.command, 0),
        force_limit_respected=bool(np.abs(run.tau).max() <= design.max_force + LIMIT_TOL) if run.tau.size else True,
        speed_limit_respected=bool(np.abs(run.leg_speed).max() <= design.max_speed + LIMIT_TOL)
        if run.leg_speed.size else True,
        stroke_respected=bool(np.all((legs >= lo - STROKE_TOL) & (legs <= hi + STROKE_TOL))),
        worst_condition_number=fl(1.0 / max(ic.min(), 1e-300)) if ic.size else None,
        worst_condition_number_after_acquisition=fl(1.0 / max(ic[start:].min(), 1e-300)) if ic[start:].size
        else None,
        rms_euler_error_deg=cast("tuple[float, float, float]",  # q_err, leg_err: (n, 3)
                                 tuple(float(v) for v in np.degrees(np.sqrt(np.mean(q_err**2, axis=0))))),
        rms_leg_error_mm=cast("tuple[float, float, float]",
                              tuple(float(v) for v in 1e3 * np.sqrt(np.mean(leg_err**2, axis=0)))),
        duration_s=float(t[-1] - t[0]) if t.size else 0.0,
        status=status,
        out_of_reach_fraction=min(float(np.count_nonzero(~reach[held]) * dt), span) / span if span > 0 else 0.0,
    )

