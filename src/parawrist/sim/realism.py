"""Sensing and actuation realism of a closed loop (``docs/conventions.md``, "Sensing and actuation realism").

A :class:`Realism` record says what a real device adds to the ideal loop (the controller reading the
true state, the plant applying the command at once):

* ``encoders``: leg lengths quantised to 1 um plus 0.3 um RMS white noise, sampled at the control
  rate; the controller's orientation comes from them by forward-kinematics tracking and its rates
  from a filter, so it never sees the true state;
* ``latency``: those readings reach the controller one control period late;
* ``friction``: the actuators' force follows the command through a first-order lag of 2 ms, and each
  leg has 5 N Coulomb plus 10 N s/m viscous friction opposing its speed.

Options combine with ``+`` (:meth:`Realism.parse`: ``"encoders+friction+latency"``).  A stronger
(or weaker) device scales them: ``Realism.parse("encoders+friction+latency", noise_scale=10,
friction_scale=3)`` (3 um RMS of encoder noise, 15 N + 30 N s/m of friction); a
:class:`~parawrist.sentry.scenario.Scenario` takes such a record as its ``realism``.  The estimator's
rate tracker lowers its bandwidth for noisier encoders (:attr:`Realism.tracker_bandwidth`) and the
regularised Coulomb friction widens its speed scale for a stronger one (:func:`friction_speed_scale`);
at the conventions' values both are as tuned, so those runs are unchanged bit for bit.

The estimator keeps the device's assembly mode (docs/realism.md, "The branch is known and kept"): a
branch monitor weighs the other mode against the estimate by their leg innovations under the known
commands and switches when the estimate's mode does not explain the readings
(:func:`parawrist._core.realism.branch_monitor`).  :func:`parawrist.control.loop.real_closed_loop` runs the realistic loop
and reports it (:class:`RealRun`: ``branch_switches``, ``branch_error_detected``); it can start the
estimator on another pose than the plant (``q0_estimate``: a forced wrong branch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .._core import realism as _kr
from .._validate import flag, integer, real_number, seed_value
from ..tolerances import (
    ESTIMATOR_BANDWIDTH,
    ESTIMATOR_MAX_JUMP,
    ESTIMATOR_TRUST_SV,
    FRICTION_V_EPS,
    TRACK_REACH,
    TRACK_REACH_FLOOR,
)

if TYPE_CHECKING:
    pass

__all__ = ["Realism", "REALISM_OPTIONS", "GYRO_NOISE", "MAX_REALISM_SCALE", "NOMINAL_COULOMB", "NOMINAL_READING_ERROR",
           "branch_summary", "encoder_noise", "friction_speed_scale", "loop_act"]

#: The realism options, in their canonical order.
#: ``gyro`` (issue 18) adds a platform rate gyro to the estimator (:data:`GYRO_NOISE`): the sensor a
#: device needs so that the branch monitor tells the assembly modes apart far from the fold as well.
REALISM_OPTIONS = ("encoders", "friction", "latency", "gyro")

#: rad/s, RMS white noise of one reading of the platform rate gyro (``Realism(gyro=True)``): a MEMS
#: gyro of 0.01 deg/s/sqrt(Hz) noise density read at 1 kHz over a 500 Hz bandwidth, 0.22 deg/s; the
#: two assembly modes of a slew turn the platform the opposite way about the fold's null direction,
#: tens of deg/s apart, so the gyro tells them apart within a few readings.
GYRO_NOISE = 4e-3

#: m, the RMS error of one reading of the conventions' encoders (1 um quantum, 0.3 um RMS noise:
#: ``sqrt(1e-12 / 12 + 0.09e-12)`` = 0.42 um), at which :data:`~parawrist.tolerances.ESTIMATOR_BANDWIDTH`
#: was tuned (:attr:`Realism.tracker_bandwidth` lowers it for noisier encoders).
NOMINAL_READING_ERROR = math.sqrt((1e-6) ** 2 / 12.0 + (0.3e-6) ** 2)

#: N, the conventions' Coulomb friction of a leg (``friction``), at which
#: :data:`~parawrist.tolerances.FRICTION_V_EPS` was chosen (:func:`friction_speed_scale`).
NOMINAL_COULOMB = 5.0

#: Largest scale factor of :meth:`Realism.parse` (``noise_scale``, ``friction_scale``): issue 18 asks
#: for 10x the encoder noise and 3x the friction; 100x (30 um RMS of noise, 500 N of Coulomb friction
#: against the sentry's 100 N leg force limit, ``Design.max_force``) is past any device that could move.
MAX_REALISM_SCALE = 100.0


@dataclass(frozen=True)
class Realism:
    """What the loop adds to the ideal plant and the perfect state (SI units).

    encoder_resolution : m, quantum of the leg encoders (0: no quantisation)
    encoder_noise : m, RMS white noise of each reading
    estimate : bool, the controller's state comes from the encoders (FK tracking and a rate filter)
    latency_steps : int, control periods between a reading and its use
    force_lag : s, time constant of the actuators' first-order force lag (0: none)
    coulomb : N, Coulomb friction of each leg ; viscous : N s/m, viscous friction of each leg
    seed : int, of the encoder noise
    rate_bandwidth : rad/s, of the estimator's alpha-beta rate tracker (double pole at
    ``exp(-rate_bandwidth dt)``); None (the default): noise-aware, :attr:`tracker_bandwidth`
    (:data:`~parawrist.tolerances.ESTIMATOR_BANDWIDTH` at the conventions' encoders and less noisy
    ones, lower for noisier encoders)
    trust_sv : m/rad, the estimator takes a reading in proportion ``sigma^2 / (sigma^2 + trust_sv^2)``
    along a direction of Euler-rate Jacobian singular value ``sigma`` (near a singular pose it trusts
    its model's prediction instead; default :data:`~parawrist.tolerances.ESTIMATOR_TRUST_SV`)
    gyro : bool, a rate gyro on the platform (three axes, sampled with the encoders, through the same
    latency) whose readings feed the estimator's branch monitor: the device's assembly mode where the
    legs and their dynamics cannot tell it (a start on the wrong mode far from the fold); needs
    ``estimate`` ; gyro_noise : rad/s, its RMS white noise per reading (default :data:`GYRO_NOISE`)
    compensate : bool, add a friction feedforward to the commands (the nominal ``coulomb`` with a
    smooth sign of the reference leg speed, plus ``viscous`` times it, re-saturated): it removes the
    Coulomb offset of the controllers without (enough) integral action, the fuzzy PD and sliding
    mode (0.022 deg -> 0.0037 deg walking) and the leg servo (0.24 deg -> 0.0032 deg), and is neutral
    (+-4 %) on PID and computed torque, whose integrators cancel the offset anyway
    """

    encoder_resolution: float = 0.0
    encoder_noise: float = 0.0
    estimate: bool = False
    latency_steps: int = 0
    force_lag: float = 0.0
    coulomb: float = 0.0
    viscous: float = 0.0
    seed: int = 0
    rate_bandwidth: float | None = None
    trust_sv: float = ESTIMATOR_TRUST_SV
    compensate: bool = True
    gyro: bool = False
    gyro_noise: float = GYRO_NOISE

    def __post_init__(self) -> None:
        for name in ("encoder_resolution", "encoder_noise", "force_lag", "coulomb", "viscous"):
            real_number(name, getattr(self, name), nonnegative=True)
        real_number("gyro_noise", self.gyro_noise, positive=True)
        flag("gyro", self.gyro)
        if self.rate_bandwidth is not None:
            real_number("rate_bandwidth", self.rate_bandwidth, positive=True)
        real_number("trust_sv", self.trust_sv, nonnegative=True)
        flag("estimate", self.estimate)
        flag("compensate", self.compensate)
        integer("latency_steps", self.latency_steps, 0, 1000)
        seed_value(self.seed)
        if (self.encoder_resolution > 0 or self.encoder_noise > 0 or self.latency_steps > 0) and not self.estimate:
            raise ValueError("estimate: encoder quantisation, noise or latency need estimate=True (the controller "
                             "reads the encoders)")
        if self.gyro and not self.estimate:
            raise ValueError("gyro: the rate gyro feeds the estimator; it needs estimate=True")

    @property
    def ideal(self) -> bool:
        """Nothing added: the controller reads the true state and the plant applies the command."""
        return self == Realism(seed=self.seed, rate_bandwidth=self.rate_bandwidth, trust_sv=self.trust_sv,
                               compensate=self.compensate, gyro_noise=self.gyro_noise)

    @property
    def options(self) -> tuple[str, ...]:
        """The realism options this record has, in the canonical order (:data:`REALISM_OPTIONS`):
        ``encoders`` (a quantum or noise), ``friction`` (friction or a force lag), ``latency``, ``gyro``."""
        has = {"encoders": self.encoder_resolution > 0 or self.encoder_noise > 0,
               "friction": self.coulomb > 0 or self.viscous > 0 or self.force_lag > 0,
               "latency": self.latency_steps > 0, "gyro": self.gyro}
        return tuple(n for n in REALISM_OPTIONS if has[n])

    @property
    def label(self) -> str:
        """What a report prints for this record: its options joined by ``+`` (``"ideal"`` for none),
        followed by what differs from the nominal record of those options, if anything, e.g.
        ``"encoders+friction (encoder_noise 3e-06, coulomb 15, viscous 30)"`` (SI units)."""
        spec = "+".join(self.options)
        nominal = Realism.parse(spec, seed=self.seed)
        diff = [f"{f.name} {getattr(self, f.name):g}" if isinstance(getattr(self, f.name), float)
                else f"{f.name} {getattr(self, f.name)}" for f in fields(self)
                if f.name != "seed" and getattr(self, f.name) != getattr(nominal, f.name)]
        return (spec or "ideal") + (f" ({', '.join(diff)})" if diff else "")

    @property
    def reading_error(self) -> float:
        """m, the RMS error of one encoder reading: the quantum's uniform error and the white noise,
        ``sqrt(encoder_resolution^2 / 12 + encoder_noise^2)`` (0.42 um for the conventions' encoders)."""
        return math.sqrt(self.encoder_resolution ** 2 / 12.0 + self.encoder_noise ** 2)

    @property
    def tracker_bandwidth(self) -> float:
        """rad/s, the bandwidth of the estimator's alpha-beta tracker: ``rate_bandwidth`` if given,
        else noise-aware, ``ESTIMATOR_BANDWIDTH sqrt(e_nom / e)`` for a reading error ``e``
        (:attr:`reading_error`) above the conventions' ``e_nom`` (:data:`NOMINAL_READING_ERROR`),
        and ``ESTIMATOR_BANDWIDTH`` at or below it.

        The steady-state Kalman filter of a constant-velocity model driven by white acceleration of
        PSD ``q`` (the model's errors) and read with white noise of variance ``e^2`` has its
        (critically damped) poles at ``w ~ (q / (e^2 dt))^(1/4)``: ``w`` goes as ``e^(-1/2)``.
        Measured on Tab. 2 walking with 10x the encoder noise (3 um RMS, ``e`` = 3.0 um, ``w`` = 111
        rad/s): chatter 1.5-2.3 % -> about 0.1 %, the RMS pointing error lower too (issue 18); the
        tuned 300 rad/s is not raised for better encoders (800 lets the noise into the rates).
        """
        if self.rate_bandwidth is not None:
            return float(self.rate_bandwidth)
        e = self.reading_error
        if not self.estimate or e <= NOMINAL_READING_ERROR:
            return ESTIMATOR_BANDWIDTH
        return ESTIMATOR_BANDWIDTH * math.sqrt(NOMINAL_READING_ERROR / e)

    def tracker_gains(self, dt: float) -> tuple[float, float]:
        """``(alpha, beta)`` of the estimator's alpha-beta tracker at the control period ``dt`` (s).

        The tracker ``x = g + alpha r``, ``v = v + beta r / dt`` (``g`` the constant-velocity
        prediction, ``r`` the innovation) has the characteristic polynomial
        ``z^2 - (2 - alpha - beta) z + (1 - alpha)``; a double pole at ``p = exp(-w dt)``
        (critically damped, ``w`` = :attr:`tracker_bandwidth`) gives ``alpha = 1 - p^2``,
        ``beta = (1 - p)^2``.
        """
        p = math.exp(-self.tracker_bandwidth * real_number("dt", dt, positive=True))
        return 1.0 - p * p, (1.0 - p) ** 2

    @classmethod
    def parse(cls, spec: str, *, seed: int = 0, noise_scale: float = 1.0, friction_scale: float = 1.0) -> Realism:
        """The realism of options joined by ``+`` (``""`` or ``"ideal"``: none), e.g. ``"encoders+latency"``.

        ``noise_scale`` and ``friction_scale`` (dimensionless, positive, at most
        :data:`MAX_REALISM_SCALE`) make a device with stronger (or weaker) sensing and actuation
        imperfections than the conventions' nominal one: ``encoders`` with ``noise_scale`` times the
        0.3 um RMS encoder noise (the 1 um quantum unchanged), ``friction`` with ``friction_scale``
        times the 5 N Coulomb and 10 N s/m viscous friction (the 2 ms force lag unchanged), e.g.
        ``Realism.parse("encoders+friction+latency", noise_scale=10, friction_scale=3)`` (issue 18:
        3 um RMS, 15 N + 30 N s/m).  A scale other than 1 needs its option in ``spec``.  At 1 (the
        default) the record is the nominal one, field for field.

        ``ValueError`` naming an unknown or repeated option, or a bad scale (``noise_scale``,
        ``friction_scale``).
        """
        ns = real_number("noise_scale", noise_scale, positive=True)
        fs = real_number("friction_scale", friction_scale, positive=True)
        for name, x in (("noise_scale", ns), ("friction_scale", fs)):
            if x > MAX_REALISM_SCALE:
                raise ValueError(f"{name}: must be at most {MAX_REALISM_SCALE:g}, got {x:g}")
        if not isinstance(spec, str):
            raise ValueError(f"realism: expected options joined by '+', got {spec!r}")
        names = [] if spec in ("", "ideal") else spec.split("+")
        bad = [n for n in names if n not in REALISM_OPTIONS]
        if bad:
            raise ValueError(f"realism: unknown option {bad[0]!r} in {spec!r}; choose from {', '.join(REALISM_OPTIONS)} "
                             "joined by '+'")
        if len(set(names)) != len(names):
            raise ValueError(f"realism: an option is repeated in {spec!r}")
        kw: dict = {"seed": seed}
        if "encoders" in names or "latency" in names:
            kw["estimate"] = True
        if ns != 1.0 and "encoders" not in names:
            raise ValueError(f"noise_scale: scales the encoder noise; {spec!r} has no 'encoders' (got {ns:g})")
        if fs != 1.0 and "friction" not in names:
            raise ValueError(f"friction_scale: scales the legs' friction; {spec!r} has no 'friction' (got {fs:g})")
        if "encoders" in names:
            kw.update(encoder_resolution=1e-6, encoder_noise=0.3e-6 * ns)
        if "latency" in names:
            kw["latency_steps"] = 1
        if "friction" in names:
            kw.update(force_lag=2e-3, coulomb=NOMINAL_COULOMB * fs, viscous=10.0 * fs)
        if "gyro" in names:
            kw.update(gyro=True, estimate=True)
        return cls(**kw)

    @staticmethod
    def canonical(spec: str) -> str:
        """``spec``'s options in the canonical order (``"latency+encoders"`` -> ``"encoders+latency"``)."""
        Realism.parse(spec)
        names = set() if spec in ("", "ideal") else set(spec.split("+"))
        return "+".join(n for n in REALISM_OPTIONS if n in names)


def loop_act(realism: Realism, control_dt: float, *, monitor: bool = True) -> _kr.Act:
    """The compiled loop's constants (:class:`parawrist._core.realism.Act`) of ``realism`` at the control
    period ``control_dt`` (s); ``monitor``: run the branch monitor (off only to measure without it)."""
    if not isinstance(realism, Realism):
        raise TypeError(f"realism: expected a parawrist.sim.realism.Realism, got {type(realism).__name__}")
    alpha, beta = realism.tracker_gains(control_dt)
    friction = realism.coulomb > 0 or realism.viscous > 0
    return _kr.Act(estimate=bool(realism.estimate), resolution=float(realism.encoder_resolution),
                   latency=int(realism.latency_steps), alpha=alpha, beta=beta, reach_k=TRACK_REACH,
                   reach_floor=TRACK_REACH_FLOOR, max_jump=ESTIMATOR_MAX_JUMP,
                   trust_sv=realism.trust_sv, lag=float(realism.force_lag),
                   coulomb=float(realism.coulomb), viscous=float(realism.viscous), v_eps=friction_speed_scale(realism),
                   ff=bool(realism.compensate and friction), monitor=flag("monitor", monitor),
                   gyro=bool(realism.gyro), gyro_noise=float(realism.gyro_noise))


def friction_speed_scale(realism: Realism) -> float:
    """m/s, the speed scale ``v_eps`` of the regularised Coulomb friction of ``realism``
    (:func:`parawrist._core.realism.leg_friction`, ``coulomb tanh(v / v_eps)``):
    :data:`~parawrist.tolerances.FRICTION_V_EPS` up to the conventions' 5 N (:data:`NOMINAL_COULOMB`),
    and in proportion to ``coulomb`` above it, so that the slope at rest, ``coulomb / v_eps``, keeps
    the step ratio ``h coulomb / (v_eps m)`` at the 0.86 for which ``FRICTION_V_EPS`` was chosen
    (explicit RK4 accurate below 1, stable below 2.78).  At 3x the friction (15 N) the fixed scale
    gave 2.6, next to the stability limit: the fuzzy PD and sliding mode, without integral action,
    stuck 0.57 mrad off their aim (RMS pointing error 0.70 mrad, against 0.063 with the scaled one;
    issue 18)."""
    return FRICTION_V_EPS if realism.coulomb <= NOMINAL_COULOMB else FRICTION_V_EPS * (realism.coulomb / NOMINAL_COULOMB)


def encoder_noise(realism: Realism, n: int) -> npt.NDArray[np.float64]:
    """(n, 3) m: the encoder noise of ``n`` periods (seeded by ``realism.seed``; zeros without noise);
    with the gyro (n, 6), its noise (rad/s) in columns 3-5, drawn after the encoders' from the same
    generator (the encoder noise is the same with or without the gyro)."""
    rng = np.random.default_rng(realism.seed)
    enc = rng.standard_normal((n, 3)) * realism.encoder_noise if realism.encoder_noise > 0 else np.zeros((n, 3))
    if not realism.gyro:
        return enc
    return np.hstack([enc, rng.standard_normal((n, 3)) * realism.gyro_noise])


def branch_summary(flags: npt.ArrayLike, control_dt: float) -> tuple[int, bool, float | None]:
    """``(branch_switches, branch_error_detected, first_branch_error_s)`` of a realistic run's flags
    (:attr:`parawrist._core.realism.RealTrace.flags`, one per period of ``control_dt`` s): the periods
    at which the estimate switched to the other assembly mode, whether the branch monitor ever found
    the estimate on the wrong mode, and the time of the first such period (None: never)."""
    f = np.asarray(flags, dtype=np.int64)
    err = np.flatnonzero(f & _kr.BRANCH_ERROR)
    return (int(np.count_nonzero(f & _kr.BRANCH_SWITCH)), bool(err.size),
            float(err[0] * control_dt) if err.size else None)
