"""Controllers of the wrist (paper §9): kinematic leg servos, PID, fuzzy PD, fuzzy sliding mode, computed torque.

Every controller is a frozen value with the same interface:

* ``pack(design)`` -> the compiled loop's :class:`parawrist._core.loop.Law` record, and
* ``step(design, state, q, qd, ref, dt)`` -> ``(tau, state)`` for a Python loop
  (the same compiled step; the state is a small array, never hidden in the object).

All are sampled-data (one command per control period, held by the plant),
saturate their leg-force command at ``design.max_force`` (direction-preserving
scaling), and hold their integrator while saturated (anti-windup).  The
controllers in joint space map their generalised force ``u`` (N m, Euler-angle
coordinates) to leg forces through the Euler-rate Jacobian, ``J_q^T tau = u``,
solved by damped least squares (bounded near singularities).

Tuning (:func:`tuned`) is systematic, not by trial and error: the plant is
linearised at a nominal pose as three decoupled axes with the inertia
``M_jj(q_nom)`` of Eq. 18 and every controller is given the same closed-loop
bandwidth ``omega`` (rad/s): a triple pole at ``-omega`` for the PID,
``(s + omega)^3`` error dynamics for computed torque and, in every leg at every pose, for the
leg servo (scheduled on the pose's reflected inertia), the small-signal gains of
the PD for the fuzzy PD (its rule table is close to linear near zero) and
``lambda = omega`` for the sliding surface.

Every command then passes the compiled loop's safety tail (:func:`parawrist._core.loop.controller_step`):
the force saturation, the leg-speed guard and the stroke guard (``docs/sentry.md``, "Safety layer").  ``omega`` itself is chosen by a
one-dimensional search on the scenario (:func:`parawrist.sentry.tuning.tune_bandwidth`; the
chosen values and the scan behind them are ``parawrist.sentry.scenario.DEFAULT_BANDWIDTH``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .._core import loop as _kl
from .._core.dynamics import Bodies, omega_terms_batch
from .._core.fuzzy import FIS_WORK
from .._validate import flag, integer, readonly
from ..design import Design, as_design
from ..dynamics._checks import number
from ..dynamics.bodies import MassModel, bodies_arg, mass_model
from ..dynamics.model import check_state, mass_matrix, plant_record
from ..errors import SingularPoseError
from ..kinematics.inverse import ik
from ..kinematics.jacobian import jacobian_euler
from ..tolerances import (
    DEFAULT_DAMPING,
    FIS_SLOPE_STEP,
    FUZZY_MAX_GRID,
    GUARD_BRAKE_FRACTION,
    GUARD_MARGIN,
    GUARD_TRIGGER_FRACTION,
    GUARD_TRIGGER_GRID,
    JACOBIAN_SINGULAR,
    MAX_BANDWIDTH,
    MAX_DAMPING,
    MAX_GAIN,
    MIN_FUZZY_SCALE,
)
from .fuzzy import FuzzySystem, fuzzy_pd_system, fuzzy_smc_system

__all__ = ["Controller", "LegServo", "PID", "FuzzyPD", "FuzzySMC", "ComputedTorque", "tuned", "CONTROLLERS",
           "DEFAULT_DAMPING", "NOMINAL_POSE"]

#: Linearisation pose for tuning (rad): mid-way along the sentry path.
NOMINAL_POSE = (0.3, -0.07, 0.5)

#: Stand-ins for the Law fields a controller kind does not use (same types as the used ones).
_NO_FIS = readonly(np.zeros(1))
_NO_MODEL = Bodies(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(3), np.zeros((3, 3)), np.zeros(3))  # Python step's plant
_ZERO3 = (0.0, 0.0, 0.0)


def _v3(x, name, *, lo=0.0, positive=False):
    """A per-axis gain: a number or three, each finite and in ``[lo, MAX_GAIN]`` (``> 0`` if
    ``positive``), as a tuple of three floats; else ``ValueError`` naming ``name``."""
    items = x if isinstance(x, (tuple, list, np.ndarray)) else (x,)
    if np.ndim(items) != 1 or len(items) not in (1, 3):
        raise ValueError(f"{name}: expected a number or 3 numbers, got {x!r}")
    vals = tuple(number(name, v, lo=lo, hi=MAX_GAIN, positive=positive) for v in items)
    return vals * 3 if len(vals) == 1 else vals


def _set(obj, **values):
    """Store normalised field values on a frozen controller (in ``__post_init__``)."""
    for k, v in values.items():
        object.__setattr__(obj, k, v)


def _damping(v):
    return number("damping", v, lo=0.0, hi=MAX_DAMPING, unit="m/rad")


def _n_out(v):
    return integer("n_out", v, 3, FUZZY_MAX_GRID)


@functools.lru_cache(maxsize=32)
def _worst_braking(design: Design) -> float:
    """The smallest braking deceleration the stroke guard assumes (m/s^2, :func:`parawrist._core.loop.braking`
    for every pattern of the legs' directions of motion, gravity included) over a grid of the Euler box (:data:`GUARD_TRIGGER_GRID` per angle over
    +-90 deg, poses within the stroke only) with the design's default bodies; the guard's cheap test
    assumes a fraction of it."""
    g = np.linspace(-0.5 * math.pi, 0.5 * math.pi, GUARD_TRIGGER_GRID)[1:-1]  # off gimbal lock
    q = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    legs = ik(design, q)
    q = np.ascontiguousarray(q[np.all((legs >= design.stroke[0]) & (legs <= design.stroke[1]), axis=1)])
    if q.shape[0] == 0:
        q = np.zeros((1, 3))
    n = q.shape[0]
    M, h, J = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3))
    geo = plant_record(design).geo
    omega_terms_batch(geo, mass_model(design).record(), q, np.zeros_like(q), M, h, J)
    X = np.linalg.solve(M, np.swapaxes(J, 1, 2))  # M^-1 J^T
    lam = J @ X
    b = -np.einsum("nij,nj->ni", J, np.linalg.solve(M, h[..., None])[..., 0])
    worst = np.inf
    for i in range(3):
        for sign in (1.0, -1.0):
            for dd in ((1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, -1.0), (-1.0, 1.0, 1.0)):
                v = np.array(dd) * sign
                worst = min(worst, min(_kl.braking(lam[k], b[k], v, i, sign, float(design.max_force),
                                                   GUARD_BRAKE_FRACTION) for k in range(n)))
    return worst


def guard_record(design: Design, *, on: bool = True) -> np.ndarray:
    """The stroke guard's constants of :class:`parawrist._core.loop.Law` for ``design``
    (:data:`parawrist._core.loop.GUARD_SIZE`,): on/off, the margin (m), the cheap test's braking
    acceleration (m/s^2, a fraction of :func:`_worst_braking`) and the fraction of a leg's sure
    authority the guard plans with."""
    g = np.zeros(_kl.GUARD_SIZE)
    g[_kl.G_ON] = 1.0 if on else 0.0
    g[_kl.G_MARGIN] = GUARD_MARGIN
    g[_kl.G_ATRIG] = GUARD_TRIGGER_FRACTION * _worst_braking(as_design(design))
    g[_kl.G_FRACTION] = GUARD_BRAKE_FRACTION
    return readonly(g)


def _law(kind: int, damping: float, design: Design, *, kp=_ZERO3, kd=_ZERO3, ki=_ZERO3, i_limit=_ZERO3,
         lam=_ZERO3, x_scale=_ZERO3, dx_scale=_ZERO3, out_gain=_ZERO3, fis: np.ndarray = _NO_FIS,
         model: Bodies | None = None, kd_eff=_ZERO3) -> _kl.Law:
    """The one place a :class:`parawrist._core.loop.Law` is built: ``model`` the controller's own
    (default the design's, :func:`mass_model`; the stroke guard of every controller uses it), the
    design's stroke guard (:func:`guard_record`) and ``kd_eff``, the derivative gain the stability
    schedule of the Euler-angle laws assumes (:func:`parawrist._core.loop.stability_scale`)."""
    def v(x) -> np.ndarray:
        return np.array(x, dtype=np.float64)

    rec = mass_model(design).record() if model is None else model
    return _kl.Law(kind, v(kp), v(kd), v(ki), v(i_limit), v(lam), v(x_scale), v(dx_scale), v(out_gain),
                   float(damping), fis, rec, guard_record(design), v(kd_eff))


def _fis_slope(system: FuzzySystem, index: int, h: float = FIS_SLOPE_STEP) -> float:
    """The slope at zero of a normalised fuzzy system's output along its input ``index`` (0 or 1), per
    unit of that normalised input: a central difference over ``+-h``."""
    if system.n_inputs == 2:
        a, b = ((h, 0.0), (-h, 0.0)) if index == 0 else ((0.0, h), (0.0, -h))
        return float((system.evaluate(*a) - system.evaluate(*b)) / (2.0 * h))
    return float((system.evaluate(h) - system.evaluate(-h)) / (2.0 * h))


def _fis(system: FuzzySystem) -> np.ndarray:
    if system.work_size > FIS_WORK:
        raise ValueError(f"n_out: the fuzzy system needs {system.work_size} scratch entries, more than {FIS_WORK}")
    return system.packed()


class Controller:
    """The interface every controller shares: ``pack``, ``init_state``, ``step`` (module docstring)."""

    name = "base"
    damping: float

    def pack(self, design: Design) -> _kl.Law:
        """The compiled loop's record of this controller on ``design`` (validates the gains)."""
        raise NotImplementedError

    def init_state(self) -> npt.NDArray[np.float64]:
        """A fresh controller state (STATE_SIZE,) = (9,): the integrator (3), the saturation flag, the previous
        leg speeds (3) and the stability schedule's scale and countdown (:mod:`parawrist._core.loop`)."""
        return np.zeros(_kl.STATE_SIZE)

    def step(self, design: Design, state: npt.ArrayLike, q: npt.ArrayLike, qd: npt.ArrayLike,
             ref: tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike], dt: float
             ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """One control step in Python: ``ref = (q_r, qd_r, qdd_r)`` (3,) each (rad, rad/s, rad/s^2),
        ``dt`` s; returns ``(tau (3,) N, the next state)`` (the compiled step of the closed loop)."""
        st = np.array(state, dtype=np.float64, copy=True)
        if st.shape != (_kl.STATE_SIZE,) or not np.all(np.isfinite(st)):
            # (the compiled step indexes the state without bounds checks: a shorter one would be overrun)
            raise ValueError(f"state: expected the ({_kl.STATE_SIZE},) finite state of init_state() or of the "
                             f"previous step, got shape {st.shape}")
        tau = np.empty(3)
        qr, qdr, qddr = (np.array(x, dtype=np.float64) for x in ref)
        # the step reads the plant's geometry and limits only, not its bodies
        _kl.controller_step_alone(self.pack(design), plant_record(design, _NO_MODEL), st,
                                  np.array(q, dtype=np.float64), np.array(qd, dtype=np.float64), qr, qdr, qddr,
                                  float(dt), tau)
        return tau, st


@dataclass(frozen=True)
class LegServo(Controller):
    """Kinematic (leg) control for surveillance (§9): IK of the reference, one servo per leg.

    The errors are the leg lengths ``e_i = d_ri - d_i`` (IK of the reference) and their rates; the
    platform's orientation is not an error (the legs are).  Two laws:

    * ``scheduled=False``, the paper's fixed-gain leg PID:
      ``tau_i = kp e_i + kd e_dot_i + ki int e_i``; kp N/m, kd N s/m, ki N/(m s).  With one set of
      gains for every pose, ``kd dt / m`` outgrows the discrete-time stability bound where the
      leg's reflected inertia ``m`` is small: a Nyquist-rate limit cycle (issue 10).
    * ``scheduled=True`` (what :func:`tuned` builds): the gains are leg accelerations, scheduled on
      the pose's reflected inertia ``M_d(q) = J^-T M_w J^-1`` from the controller's ``model``
      (default the design's): ``tau = M_d(q) (d_ddot_r + kd e_dot + kp e + ki int e - J_dot w)
      + J^-T h_w`` (leg-space computed torque, damped near singular poses), so every leg's error
      follows ``e_ddot + kd e_dot + kp e + ki int e = 0`` at every pose; kp 1/s^2, kd 1/s, ki 1/s^3.
      Large errors slew each leg at no more than ``LEG_SERVO_SPEED * max_speed``.  Leg lengths do not
      identify the assembly mode, and near the singular surface they hardly see the orientation's
      error along the weakly actuated direction: far from the reference (1-2 deg), near the singular
      surface or across it from the reference, the platform's angular acceleration is blended with
      the task-space one, computed torque on the Euler-angle error with the same gains (no integral;
      its slews too at ``LEG_SERVO_SPEED * max_speed``), fully beyond 2 deg, across the surface or
      close to it (:func:`parawrist._core.loop.leg_servo_scheduled`).  Tracking (errors below 1 deg,
      away from the singular surface) is by the legs alone.  This is what brings the sentry from its
      near-singular start pose onto any static target in reach within 0.75 s (issue 18: before, a
      first slew mostly in yaw took 2.5-10 s or never began).

    i_limit m s (the integrator's clamp).
    """

    kp: float = 2.0e4
    kd: float = 300.0
    ki: float = 1.0e5
    i_limit: float = 1e-3
    damping: float = DEFAULT_DAMPING
    scheduled: bool = False
    model: MassModel | None = None
    name: str = field(default="kinematic", init=False)

    def __post_init__(self) -> None:
        _set(self, **{k: number(k, getattr(self, k), lo=0.0, hi=MAX_GAIN) for k in ("kp", "kd", "ki", "i_limit")},
             damping=_damping(self.damping), scheduled=flag("scheduled", self.scheduled),
             model=bodies_arg(self.model, "model"))

    def pack(self, design: Design) -> _kl.Law:
        prm = np.array([self.kp, self.kd, self.ki, self.i_limit], dtype=np.float64)
        kp, kd, ki, il = ((float(x),) * 3 for x in prm)
        model = None if self.model is None else self.model.record()
        kind = _kl.KINEMATIC_SCHEDULED if self.scheduled else _kl.KINEMATIC
        return _law(kind, self.damping, design, kp=kp, kd=kd, ki=ki, i_limit=il, model=model)


@dataclass(frozen=True)
class PID(Controller):
    """PID on the Euler-angle error (§9.1): ``u = Kp e + Kd e_dot + Ki int e``, diagonal gains.

    kp N m/rad, kd N m s/rad, ki N m/(rad s) per axis (roll, pitch, yaw); i_limit rad s.
    """

    kp: tuple = (10.0, 10.0, 10.0)
    kd: tuple = (0.5, 0.5, 0.5)
    ki: tuple = (50.0, 50.0, 50.0)
    i_limit: tuple = (0.05, 0.05, 0.05)
    damping: float = DEFAULT_DAMPING
    name: str = field(default="pid", init=False)

    def __post_init__(self) -> None:
        _set(self, **{k: _v3(getattr(self, k), k) for k in ("kp", "kd", "ki", "i_limit")},
             damping=_damping(self.damping))

    def pack(self, design: Design) -> _kl.Law:
        return _law(_kl.PID, self.damping, design, kp=_v3(self.kp, "kp"), kd=_v3(self.kd, "kd"), ki=_v3(self.ki, "ki"),
                    i_limit=_v3(self.i_limit, "i_limit"), kd_eff=_v3(self.kd, "kd"))


@dataclass(frozen=True)
class FuzzyPD(Controller):
    """Fuzzy PD (§9.2) with the rule base of Tab. 1, one per Euler angle.

    ``u_j = out_gain_j * FIS(clip(e_j / e_scale_j), clip(e_dot_j / de_scale_j))``;
    e_scale rad, de_scale rad/s (the inputs' saturation points), out_gain N m.
    """

    e_scale: tuple = (0.2, 0.2, 0.2)
    de_scale: tuple = (4.0, 4.0, 4.0)
    out_gain: tuple = (2.0, 2.0, 2.0)
    n_out: int = 201
    damping: float = DEFAULT_DAMPING
    name: str = field(default="fuzzy_pd", init=False)

    def __post_init__(self) -> None:
        _set(self, e_scale=_v3(self.e_scale, "e_scale", lo=MIN_FUZZY_SCALE),
             de_scale=_v3(self.de_scale, "de_scale", lo=MIN_FUZZY_SCALE), out_gain=_v3(self.out_gain, "out_gain"),
             n_out=_n_out(self.n_out), damping=_damping(self.damping))

    def system(self) -> FuzzySystem:
        """The normalised Tab. 1 system (unit scales and gain; the controller scales around it)."""
        return fuzzy_pd_system(1.0, 1.0, 1.0, n_out=self.n_out)

    def pack(self, design: Design) -> _kl.Law:
        es, ds, g = _v3(self.e_scale, "e_scale"), _v3(self.de_scale, "de_scale"), _v3(self.out_gain, "out_gain")
        if min(es + ds) <= 0:
            raise ValueError("FuzzyPD: e_scale and de_scale must be positive")
        sys = self.system()
        kd_eff = np.asarray(g) * _fis_slope(sys, 1) / np.asarray(ds)  # d u / d e_dot at zero error
        return _law(_kl.FUZZY_PD, self.damping, design, x_scale=es, dx_scale=ds, out_gain=g, fis=_fis(sys),
                    kd_eff=kd_eff)


@dataclass(frozen=True)
class FuzzySMC(Controller):
    """Fuzzy sliding-mode P controller (§9.3) with Tab. 3, one per Euler angle.

    Sliding variable ``v_j = e_dot_j + lam_j e_j`` (``lam`` 1/s), ``u_j = out_gain_j FIS(clip(v_j / v_scale_j))``;
    v_scale rad/s, out_gain N m.
    """

    lam: tuple = (20.0, 20.0, 20.0)
    v_scale: tuple = (4.0, 4.0, 4.0)
    out_gain: tuple = (2.0, 2.0, 2.0)
    n_out: int = 201
    damping: float = DEFAULT_DAMPING
    name: str = field(default="fuzzy_smc", init=False)

    def __post_init__(self) -> None:
        _set(self, lam=_v3(self.lam, "lam", positive=True), v_scale=_v3(self.v_scale, "v_scale", lo=MIN_FUZZY_SCALE),
             out_gain=_v3(self.out_gain, "out_gain"), n_out=_n_out(self.n_out), damping=_damping(self.damping))

    def system(self) -> FuzzySystem:
        """The normalised Tab. 3 system (unit scale and gain; the controller scales around it)."""
        return fuzzy_smc_system(1.0, 1.0, n_out=self.n_out)

    def pack(self, design: Design) -> _kl.Law:
        lam, vs, g = _v3(self.lam, "lam"), _v3(self.v_scale, "v_scale"), _v3(self.out_gain, "out_gain")
        if min(vs) <= 0 or min(lam) <= 0:
            raise ValueError("FuzzySMC: lam and v_scale must be positive")
        sys = self.system()
        kd_eff = np.asarray(g) * _fis_slope(sys, 0) / np.asarray(vs)  # d u / d e_dot (v = e_dot + lam e)
        return _law(_kl.FUZZY_SMC, self.damping, design, lam=lam, x_scale=vs, out_gain=g, fis=_fis(sys),
                    kd_eff=kd_eff)


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Model-based control (beyond the paper): computed torque with the controller's own model.

    ``u = M^(q) (q_ddot_r + Kd e_dot + Kp e + Ki int e) + C^(q, q_dot) q_dot + K^(q)`` with the
    hats from ``model`` (a :class:`MassModel` that may differ from the plant's, e.g.
    ``mass_model(design).scaled(1.2)``); the reference's acceleration is the feed-forward of
    the target's predicted motion.  kp 1/s^2, kd 1/s, ki 1/s^3, i_limit rad s.
    """

    kp: tuple = (1600.0, 1600.0, 1600.0)
    kd: tuple = (80.0, 80.0, 80.0)
    ki: tuple = (0.0, 0.0, 0.0)
    i_limit: tuple = (0.05, 0.05, 0.05)
    model: MassModel | None = None
    damping: float = DEFAULT_DAMPING
    name: str = field(default="computed_torque", init=False)

    def __post_init__(self) -> None:
        _set(self, **{k: _v3(getattr(self, k), k) for k in ("kp", "kd", "ki", "i_limit")},
             model=bodies_arg(self.model, "model"), damping=_damping(self.damping))

    def pack(self, design: Design) -> _kl.Law:
        model = mass_model(design) if self.model is None else self.model
        return _law(_kl.COMPUTED_TORQUE, self.damping, design, kp=_v3(self.kp, "kp"), kd=_v3(self.kd, "kd"),
                    ki=_v3(self.ki, "ki"), i_limit=_v3(self.i_limit, "i_limit"), model=model.record())


CONTROLLERS = ("kinematic", "pid", "fuzzy_pd", "fuzzy_smc", "computed_torque")


def _axis_inertia(design: Design, q_nom, bodies: MassModel | None):
    M = mass_matrix(design, q_nom, bodies=bodies)
    return np.diag(M).copy(), M


def _fis_slopes(sys2, sys1):
    """The small-signal slopes the tuning matches (h = 1e-3): fuzzy PD's along e and e_dot, fuzzy SMC's."""
    return _fis_slope(sys2, 0, 1e-3), _fis_slope(sys2, 1, 1e-3), _fis_slope(sys1, 0, 1e-3)


def tuned(name: str, design: Design, omega: float, *, q_nom: npt.ArrayLike = NOMINAL_POSE,
          bodies: MassModel | None = None, e_scale: float = 0.3) -> Controller:
    """A controller of family ``name`` tuned for closed-loop bandwidth ``omega`` (rad/s).

    Linearised plant: ``M_jj(q_nom) q_ddot_j = u_j`` per axis.  Gains:

    * ``pid``: triple pole at ``-omega``: ``kp = 3 m omega^2``, ``kd = 3 m omega``, ``ki = m omega^3``;
    * ``computed_torque``: ``(s + omega)^3``: ``kp = 3 omega^2``, ``kd = 3 omega``, ``ki = omega^3``;
    * ``fuzzy_pd``: the PD part of the PID above reproduced by the rule base's small-signal
      slopes; ``e_scale`` (rad) sets where the fuzzy inputs saturate;
    * ``fuzzy_smc``: ``lam = omega``, the same derivative gain as the PD;
    * ``kinematic``: the leg servo scheduled on the pose's reflected inertia
      (``LegServo(scheduled=True)``), ``(s + omega)^3`` error dynamics of every leg length:
      ``kp = 3 omega^2``, ``kd = 3 omega``, ``ki = omega^3``, at every pose (``q_nom`` is only checked
      to be away from singularities); the same ``kp``, ``kd`` on the Euler angles where its task-space
      demand is blended in (far from the reference, near the singular surface: :class:`LegServo`).  (It used to be the fixed-gain leg PID with the mean reflected
      inertia at ``q_nom``, which limit-cycles at the Nyquist rate where that inertia is smaller.)
    """
    if not isinstance(name, str) or name not in CONTROLLERS:
        raise ValueError(f"name: unknown controller family {name!r}; choose one of {CONTROLLERS}")
    design = as_design(design)
    omega = number("omega", omega, positive=True, hi=MAX_BANDWIDTH, unit="rad/s")
    e_scale = number("e_scale", e_scale, lo=MIN_FUZZY_SCALE, hi=MAX_GAIN, unit="rad")
    bodies_arg(bodies)
    q_nom = check_state(design, q_nom, stroke=False, names=("q_nom", "qd"))
    if q_nom.shape != (3,):
        raise ValueError(f"q_nom: expected one pose of shape (3,), got shape {q_nom.shape}")
    m, M = _axis_inertia(design, q_nom, bodies)
    if name == "pid":
        return PID(kp=tuple(3 * m * omega**2), kd=tuple(3 * m * omega), ki=tuple(m * omega**3))
    if name == "computed_torque":
        return ComputedTorque(kp=(3 * omega**2,) * 3, kd=(3 * omega,) * 3, ki=(omega**3,) * 3,
                              model=bodies)
    if name in ("fuzzy_pd", "fuzzy_smc"):
        s_e, s_de, s_v = _fis_slopes(fuzzy_pd_system(1.0, 1.0, 1.0), fuzzy_smc_system(1.0, 1.0))
        kp, kd = 3 * m * omega**2, 3 * m * omega
        if name == "fuzzy_pd":
            g = kp * e_scale / s_e  # small-signal: g * s_e / e_scale = kp
            de = g * s_de / kd  # g * s_de / de_scale = kd
            return FuzzyPD(e_scale=(e_scale,) * 3, de_scale=tuple(de), out_gain=tuple(g))
        vs = omega * e_scale
        g = kd * vs / s_v  # small-signal: g * s_v / v_scale = kd
        return FuzzySMC(lam=(omega,) * 3, v_scale=(vs,) * 3, out_gain=tuple(g))
    if name == "kinematic":
        Jq = jacobian_euler(design, q_nom)
        sv = np.linalg.svd(Jq, compute_uv=False)
        if not sv[-1] > JACOBIAN_SINGULAR * sv[0]:
            raise SingularPoseError(f"q_nom: the leg Jacobian is singular there (inverse condition "
                                    f"{sv[-1] / sv[0]:.2e}); choose a nominal pose away from singularities")
        return LegServo(kp=3 * omega**2, kd=3 * omega, ki=omega**3, scheduled=True, model=bodies)
    raise AssertionError(name)  # pragma: no cover - every family of CONTROLLERS is handled above
