"""The kinematic leg servo's first slew (issue 18, item 3): acquisition of static targets from the start pose.

The start pose (0.01, 0, 0) rad lies next to the singular line roll = yaw = 0, and yaw ~ 0 is badly
conditioned at any roll: there a leg-length error says next to nothing about the orientation's error
in yaw.  The leg-space law alone stalled (a target 40 deg to the right at 20 m: stuck 40 deg off for
the whole run), hunted +-12 deg in yaw at full force for 4 s (the target 4 deg away straight ahead)
and took 2.5-10 s wherever the first slew is mostly yaw.  The servo now blends in the task-space
demand (computed torque on the Euler-angle error) far from the reference and near the singular
surface (:func:`parawrist._core.loop.leg_servo_scheduled`).  Static targets: a track of two rows at
the same ground position (``CONVENTIONS.md``, "Target tracks"), mount 3 m, aim 1.5 m above the ground.
"""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core.loop import SATURATED
from parawrist.control import LegServo, closed_loop, tuned
from parawrist.sentry.scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    build_reference,
    chatter_steps,
    run_scenario,
    sentry_design,
)
from parawrist.sentry.track import Track
from parawrist.tolerances import CHATTER_LIMIT, LEG_SERVO_SPEED

DT = 1e-3
#: Issue 18's bound on acquisition from any start, s.
ACQUIRE_WITHIN = 1.5
#: The realism variant of the issue's battery.
REAL = "encoders+friction+latency"


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def static_track(distance, azimuth_deg, duration=4.0):
    """A target standing still at ``distance`` m on the ground, ``azimuth_deg`` from X towards Y
    (the map frame: X forward, Y left; the sentry's yaw is ``-azimuth``) for ``duration`` s."""
    a = math.radians(azimuth_deg)
    xy = [distance * math.cos(a), distance * math.sin(a)]
    return Track(np.array([0.0, duration]), np.array([xy, xy]), name=f"static {distance:g} m {azimuth_deg:g} deg")


def static_run(design, distance, azimuth_deg, *, realism="", seed=0, duration=4.0):
    sc = Scenario(track=static_track(distance, azimuth_deg, duration), realism=realism, seed=seed)
    ref = build_reference(design, sc)
    assert ref.reachable.all()  # the battery's targets are in reach (the condition)
    return run_scenario("kinematic", sc, design=design, reference=ref)


def saturated_reversals(run, fmax):
    """Control steps at which some leg's command reverses its change by more than 5 N while some leg
    is at the force limit (the hunting of issue 18: +-12 deg in yaw at 100 N)."""
    at_limit = np.abs(run.command).max(axis=1) >= fmax * (1.0 - 1e-9)
    return int(np.count_nonzero(chatter_steps(run.command) & at_limit))


def acquired_in_time(run):
    """The run's acquisition time (s) is defined and within :data:`ACQUIRE_WITHIN`."""
    t = run.metrics["acquisition_time_s"]
    return t is not None and t <= ACQUIRE_WITHIN


def assert_clean(design, run, *, settled=2e-4):
    """Every limit kept, no chatter, in view from the acquisition on and, over the last second, within
    ``settled`` rad of the target (before: 40 deg off where the slew stalled).  The ideal loop settles
    within 0.1 mrad (0.11 at 60 m straight ahead); with the encoders' noise and quantisation the weakly
    observed yaw near the singular surface wanders by up to ~0.2 mrad at 20 m straight ahead (1-2 mrad
    at 60 m), the field of view being +-19 mrad."""
    m = run.metrics
    assert run.status == "ok"
    assert m["force_limit_respected"] and m["speed_limit_respected"] and m["stroke_respected"]
    assert m["chatter_fraction"] < CHATTER_LIMIT and m["chatter_fraction_run"] < CHATTER_LIMIT
    assert m["fov_fraction_after_acquisition"] == 1.0  # acquired and held
    assert run.pointing_error[run.t >= run.t[-1] - 1.0].max() < settled


# ---------------------------------------------------------------------------- the cases of the issue
def test_a_target_40_deg_to_the_right_at_20_m_is_acquired(design):
    """Azimuth -40 deg at 20 m (yaw +40 deg): the leg-space law never began the slew (the platform
    sat on the singular line with the pointing error at 39.9 deg for the whole run); now 0.38 s."""
    run = static_run(design, 20.0, -40.0)
    assert acquired_in_time(run), run.metrics["acquisition_time_s"]
    assert_clean(design, run)
    assert abs(run.q[-1, 2] - math.radians(40.0)) < 1e-4  # in yaw, where it stalled


def test_the_target_straight_ahead_is_acquired_without_hunting(design):
    """The target 4.3 deg away straight ahead (20 m, yaw 0: badly conditioned at every roll): the
    leg-space law hunted +-12 deg in yaw at 100 N for 4 s (acquired after 4.1 s, 39 saturated force
    reversals); now acquired in 0.07 s with none, the yaw within 0.7 deg of the target throughout and 0.001 deg after 1 s."""
    run = static_run(design, 20.0, 0.0)
    m = run.metrics
    assert acquired_in_time(run), m["acquisition_time_s"]
    assert_clean(design, run)
    assert saturated_reversals(run, design.max_force) == 0
    assert np.abs(run.q[:, 2]).max() < math.radians(1.0)  # no excursion in yaw (0.7 deg; it was +-12 deg)
    assert np.abs(run.q[run.t >= 1.0, 2]).max() < math.radians(0.01)  # and settled


@pytest.mark.parametrize("distance,azimuth", [(5.0, 0.0), (5.0, -70.0), (20.0, -70.0), (20.0, 60.0),
                                              (60.0, -110.0), (60.0, 40.0), (60.0, 90.0)])
def test_static_targets_around_the_reach(design, distance, azimuth):
    """Targets at 5, 20 and 60 m where the first slew is mostly yaw (before: 1.0 s at 5 m straight ahead,
    5.3 and 2.8 s at 20 m, never at 60 m) or near the reach's edge (5 m at -70 deg): all within 0.75 s
    now, inside every limit."""
    run = static_run(design, distance, azimuth)
    assert acquired_in_time(run), run.metrics["acquisition_time_s"]
    assert_clean(design, run)


@pytest.mark.parametrize("distance,azimuth,seed", [(20.0, -40.0, 0), (20.0, 0.0, 1), (60.0, -60.0, 1), (60.0, 50.0, 2)])
def test_static_targets_with_realism(design, distance, azimuth, seed):
    """Encoders, friction and latency (seeded encoder noise): the same acquisitions, within 0.75 s (60 m
    at -60 and 50 deg were never acquired before, 20 m at -40 deg took 0.82 s)."""
    run = static_run(design, distance, azimuth, realism=REAL, seed=seed)
    assert acquired_in_time(run), run.metrics["acquisition_time_s"]
    assert_clean(design, run, settled=1e-3)


# ---------------------------------------------------------------------------- the law
def _task_expected(design, kp, kd, q, qd, qr, qdr, qddr, integral=None):
    """The task-space demand of the servo (:func:`parawrist._core.loop.task_accel`) in NumPy: the share
    ``s`` of the rate correction ``kp e / kd`` that keeps every leg within the slew speed, and the forces
    of the Euler acceleration ``q_ddot_r + kd e_dot + s kp e + J_q^-1 integral`` (inverse dynamics, no
    damping; ``integral`` (3,) m/s^2 the held integral's leg accelerations ``ki int e``)."""
    e, ed = qr - q, qdr - qd
    Jq = pw.jacobian_euler(design, q)
    vlim = LEG_SERVO_SPEED * design.max_speed
    a, b = Jq @ qdr, Jq @ (kp * e / kd)
    s = 1.0
    for ai, bi in zip(a, b):
        if abs(ai + s * bi) > vlim:
            s = min(s, max(((vlim if bi > 0 else -vlim) - ai) / bi, 0.0))
    qdd = qddr + kd * ed + s * kp * e + (0.0 if integral is None else np.linalg.solve(Jq, integral))
    return pw.inverse_dynamics(design, q, qd, qdd), s, Jq @ (qdr + s * kp * e / kd)


@pytest.mark.parametrize("kp,slew", [(200.0, False), (2.0e4, True)])
def test_far_from_the_reference_the_step_is_task_space_computed_torque(design, kp, slew):
    """A 3 deg error (beyond MODE_BLEND_TO, at a well-conditioned pose): the forces are the inverse
    dynamics of the Euler-angle computed torque with the law's gains, its proportional part cut to the
    share at which the fastest leg moves at LEG_SERVO_SPEED * max_speed when the error asks for more,
    plus the held integral's share (its leg accelerations ``ki int e`` as an Euler acceleration: without
    it the blend dropped the integral during tracking near the singular surface,
    tests/test_robustness_regress.py); the integrator holds."""
    kd = 40.0
    ctrl = LegServo(kp=kp, kd=kd, ki=1e5, damping=0.0, scheduled=True)
    q, qd = np.array([0.3, -0.05, 0.5]), np.array([0.02, -0.01, 0.03])
    qr = q + np.radians([3.0, -1.0, 2.0])
    qdr, qddr = np.array([0.05, 0.02, -0.04]), np.array([0.5, -0.3, 0.2])
    st0 = ctrl.init_state()
    st0[:3] = [1e-5, -2e-5, 3e-6]
    tau, st = ctrl.step(design, st0, q, qd, (qr, qdr, qddr), DT)
    expected, s, legs = _task_expected(design, kp, kd, q, qd, qr, qdr, qddr, 1e5 * st0[:3])
    without, _, _ = _task_expected(design, kp, kd, q, qd, qr, qdr, qddr)
    assert np.abs(expected - without).max() > 1.0  # N: the integral's share is not negligible here
    assert (s < 0.5) if slew else (s == 1.0)
    if slew:
        np.testing.assert_allclose(np.abs(legs).max(), LEG_SERVO_SPEED * design.max_speed, rtol=1e-12)
    assert np.abs(expected).max() < design.max_force and st[SATURATED] == 0.0  # not saturated
    np.testing.assert_allclose(tau, expected, rtol=1e-7, atol=1e-7)
    np.testing.assert_array_equal(st[:3], st0[:3])  # the integrator held


def test_near_the_singular_line_a_yaw_error_gets_a_yaw_torque(design):
    """On the line the start pose is next to (roll 0.01 deg, yaw 0) with the target 40 deg away in yaw:
    the leg errors of a yaw rotation vanish to first order there, so the leg-space law asked the
    platform for (almost) no yaw acceleration and the slew never began.  The command now drives yaw
    the right way: the generalised force on yaw, ``J_q^T tau``, is positive, and a short run from
    rest at that pose turns the platform in yaw."""
    ctrl = tuned("kinematic", design, DEFAULT_BANDWIDTH["kinematic"])
    q = np.radians([0.01, -4.29, 0.0])
    qr = np.radians([0.0, -4.29, 40.0])
    tau, _ = ctrl.step(design, ctrl.init_state(), q, np.zeros(3), (qr, np.zeros(3), np.zeros(3)), DT)
    u = pw.jacobian_euler(design, q).T @ tau  # N m on (roll, pitch, yaw)
    assert u[2] > 0.0
    n = 300
    ref = np.tile(qr, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))
    r = closed_loop(design, ctrl, *ref, q0=q)
    assert r.success and r.q[-1, 2] > math.radians(5.0)  # it was stuck below 0.01 deg


# ---------------------------------------------------------------------------- the bandwidth search
def test_the_bandwidth_search_can_require_the_first_slews():
    """``tune_bandwidth(acquire=...)``: a candidate is admissible only if it also acquires each of those
    scenarios within ``max_first_slew``; their times are in the scan.  The leg servo at its default
    bandwidth acquires the issue's two cases in 0.38 and 0.07 s, at 10 rad/s in 0.71 and 0.07 s: asking
    for 0.5 s leaves 10 rad/s out (its walking RMS, 0.19 mrad, no longer counts)."""
    from parawrist.sentry.tuning import tune_bandwidth

    statics = [Scenario(track=static_track(20.0, -40.0)), Scenario(track=static_track(20.0, 0.0))]
    omega = DEFAULT_BANDWIDTH["kinematic"]
    scan = tune_bandwidth("kinematic", omegas=(10.0, omega), acquire=statics)
    assert scan.acquire_s.shape == (2, 2) and np.all(scan.acquire_s <= ACQUIRE_WITHIN)
    assert np.all(np.isfinite(scan.rms_mrad)) and scan.best == omega
    strict = tune_bandwidth("kinematic", omegas=(10.0, omega), acquire=statics, max_first_slew=0.5)
    assert strict.acquire_s[0, 0] > 0.5 and not np.isfinite(strict.rms_mrad[0]) and strict.best == omega
    plain = tune_bandwidth("kinematic", omegas=(10.0, omega))
    np.testing.assert_array_equal(plain.rms_mrad, scan.rms_mrad)  # the walking runs are the same
    assert plain.acquire_s.shape == (2, 0)
    for bad in ({"acquire": Scenario()}, {"acquire": ["static"]}, {"max_first_slew": 0.0},
                {"max_first_slew": True}):
        with pytest.raises(ValueError, match=f"^{next(iter(bad))}:"):
            tune_bandwidth("kinematic", omegas=(omega,), **bad)
