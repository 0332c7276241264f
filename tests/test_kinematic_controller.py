"""The kinematic (leg-space) controller scheduled on the pose's reflected inertia (issue 10, part 5).

The law term by term against inverse dynamics, the sampled closed loop's stability across the
workspace (eigenvalues of the linearised one-period map) against the fixed-gain leg PID it
replaces, the start from the singular home pose in the reference's assembly mode, and chatter
below 1 % on the default scenario and on other tracks (``CONVENTIONS.md``, "Sensing and actuation").
"""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core.loop import SATURATED, STATE_SIZE
from parawrist.control import CONTROLLERS, LegServo, closed_loop, tuned
from parawrist.control.controllers import NOMINAL_POSE
from parawrist.sentry.scenario import (
    DEFAULT_BANDWIDTH,
    Scenario,
    build_reference,
    chatter_fraction,
    run_scenario,
    sentry_design,
)
from parawrist.sentry.track import Track
from parawrist.sim import simulate
from parawrist.tolerances import CHATTER_LIMIT

DT = 1e-3
OMEGA = DEFAULT_BANDWIDTH["kinematic"]
#: Poses the walking scenario visits (rad): mid-path, both ends of the first slew (the reference's
#: assembly mode and its mirror, where the fixed-gain servo sat for 23 s), the far yaw, the end.
POSES = {
    "nominal": (0.3, -0.07, 0.5),
    "first_aim": (-0.440, -0.040, -0.590),
    "mirror_mode": (-0.469, -0.040, 0.600),
    "far_yaw": (0.0, -0.059, 1.201),
    "last_point": (-0.1, -0.394, 0.983),
    "roll_flip": (0.44, -0.091, 0.161),
}


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def fixed_gain_servo(design, omega):
    """The leg servo ``tuned`` built before issue 10: one mean reflected inertia at NOMINAL_POSE."""
    M, Jq = pw.mass_matrix(design, NOMINAL_POSE), pw.jacobian_euler(design, NOMINAL_POSE)
    Ji = np.linalg.inv(Jq)
    ml = float(np.mean(np.diag(Ji.T @ M @ Ji)))
    return LegServo(kp=3 * ml * omega**2, kd=3 * ml * omega, ki=ml * omega**3)


# ---------------------------------------------------------------------------- the law
def test_tuned_gives_the_scheduled_servo(design):
    c = tuned("kinematic", design, 100.0)
    assert isinstance(c, LegServo) and c.scheduled
    assert (c.kp, c.kd, c.ki) == (3e4, 300.0, 1e6)  # (s + omega)^3 in every leg, 1/s^2, 1/s, 1/s^3
    with pytest.raises(ValueError, match="^scheduled:"):
        LegServo(scheduled=1)
    with pytest.raises(TypeError, match="^model:"):
        LegServo(model="heavy")


def _jq_dot_times(design, q, qd, h=1e-6):
    """``d/dt (J_q) qd`` by central differences along the motion."""
    return (pw.jacobian_euler(design, q + h * qd) - pw.jacobian_euler(design, q - h * qd)) / (2 * h) @ qd


def test_scheduled_step_is_leg_space_inverse_dynamics(design):
    """tau = the inverse dynamics of the Euler acceleration that gives the legs
    a = d_ddot_r + kd e_dot + kp e + ki int e (no damping: exact)."""
    kp, kd, ki, il = 2.5e4, 250.0, 4e5, 1e-3
    ctrl = LegServo(kp=kp, kd=kd, ki=ki, i_limit=il, damping=0.0, scheduled=True)
    q, qd = np.array([0.3, -0.05, 0.5]), np.array([0.05, -0.02, 0.03])
    qr, qdr, qddr = q + [1e-3, -2e-3, 1.5e-3], np.array([0.1, 0.05, -0.2]), np.array([1.0, -0.5, 0.3])
    assert np.sign(pw.jacobian_det(design, q)) == np.sign(pw.jacobian_det(design, qr))  # one assembly mode
    i0 = np.array([1e-5, -2e-5, 0.0])
    st = np.zeros(STATE_SIZE)
    st[:3] = i0
    tau, st = ctrl.step(design, st, q, qd, (qr, qdr, qddr), DT)
    d, dr = pw.ik(design, q), pw.ik(design, qr)
    Jq, Jr = pw.jacobian_euler(design, q), pw.jacobian_euler(design, qr)
    dd, ddr = Jq @ qd, Jr @ qdr
    dddr = Jr @ qddr + _jq_dot_times(design, qr, qdr)
    integ = np.clip(i0 + (dr - d) * DT, -il, il)
    np.testing.assert_allclose(st[:3], integ, rtol=1e-12, atol=1e-18)
    a = dddr + kd * (ddr - dd) + kp * (dr - d) + ki * integ
    qdd = np.linalg.solve(Jq, a - _jq_dot_times(design, q, qd))
    expected = pw.inverse_dynamics(design, q, qd, qdd)
    assert np.abs(expected).max() > 1.0 and np.abs(expected).max() < design.max_force  # not saturated
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-6)
    assert st[SATURATED] == 0.0  # not saturated


def test_in_the_other_assembly_mode_it_steers_by_the_orientation(design):
    """Across the singular surface from the reference (the signs of det J differ) the leg error would
    hold the platform in the mirror mode; the servo uses the linearised error J_q (q_r - q) there."""
    ctrl = LegServo(kp=2.5e4, kd=0.0, ki=0.0, damping=0.0, scheduled=True)  # no kd: no speed-limited slew
    q = np.array([-0.469, -0.040, 0.600])  # the mirror of qr, its leg lengths within 0.3 mm
    qr = np.array([-0.440, -0.040, -0.590])
    assert np.sign(pw.jacobian_det(design, q)) != np.sign(pw.jacobian_det(design, qr))
    assert np.abs(pw.ik(design, q) - pw.ik(design, qr)).max() < 1e-3
    tau, _ = ctrl.step(design, ctrl.init_state(), q, np.zeros(3), (qr, np.zeros(3), np.zeros(3)), DT)
    Jq = pw.jacobian_euler(design, q)
    a = 2.5e4 * Jq @ (qr - q) - _jq_dot_times(design, qr, np.zeros(3))
    expected = pw.inverse_dynamics(design, q, np.zeros(3), np.linalg.solve(Jq, a))
    scale = min(1.0, design.max_force / np.abs(expected).max())  # saturated, the direction kept
    np.testing.assert_allclose(tau, expected * scale, rtol=1e-6, atol=1e-6)


# ---------------------------------------------------------------------------- stability at 1 kHz
def _one_period(design, ctrl, qs, x):
    """The sampled loop's map over one control period, state (q, qd, integrator) (9,), reference qs at rest."""
    st = np.zeros(STATE_SIZE)
    st[:3] = x[6:]
    tau, st2 = ctrl.step(design, st, x[:3], x[3:6], (qs, np.zeros(3), np.zeros(3)), DT)
    r = simulate(design, x[:3], x[3:6], tau[None], DT, check_stroke=False)
    return np.concatenate([r.q[-1], r.qd[-1], st2[:3]])


def spectral_radius(design, ctrl, qs):
    """Largest |eigenvalue| of the one-period map linearised at rest at ``qs`` (central differences)."""
    qs = np.asarray(qs, dtype=float)
    x0 = np.zeros(9)
    x0[:3] = qs
    if not ctrl.scheduled:  # the fixed-gain servo holds gravity with its integrator at rest
        x0[6:] = pw.inverse_dynamics(design, qs, np.zeros(3), np.zeros(3)) / ctrl.ki
    steps = np.array([1e-7] * 3 + [1e-5] * 3 + [1e-9] * 3)
    J = np.empty((9, 9))
    for j in range(9):
        e = np.zeros(9)
        e[j] = steps[j]
        J[:, j] = (_one_period(design, ctrl, qs, x0 + e) - _one_period(design, ctrl, qs, x0 - e)) / (2 * steps[j])
    return float(np.abs(np.linalg.eigvals(J)).max())


def test_sampled_loop_is_stable_across_the_workspace(design):
    """At 1 kHz the scheduled servo's linearised loop has the same eigenvalues at every pose (about
    exp(-omega dt), the (s + omega)^3 design), on the path and at seeded random feasible poses; the
    fixed-gain servo it replaces leaves the unit circle where the reflected inertia is smaller than
    its mean at the nominal pose (the Nyquist-rate limit cycle of issue 10)."""
    new, old = tuned("kinematic", design, OMEGA), fixed_gain_servo(design, 100.0)
    rng = np.random.default_rng(11)
    poses = list(POSES.values())
    while len(poses) < len(POSES) + 6:
        q = rng.uniform([-0.5, -0.4, -1.2], [0.5, 0.4, 1.2])
        if pw.feasible(design, q).ok and abs(pw.jacobian_det(design, q)) > 2e-4:
            poses.append(tuple(q))
    radii = np.array([spectral_radius(design, new, q) for q in poses])
    assert np.all(radii < 0.95), radii
    np.testing.assert_allclose(radii, math.exp(-OMEGA * DT), atol=0.04)  # pose-independent
    old_radii = {k: spectral_radius(design, old, POSES[k]) for k in ("nominal", "mirror_mode", "roll_flip")}
    assert old_radii["nominal"] < 1.0  # stable where it was tuned ...
    assert old_radii["mirror_mode"] > 1.0 and old_radii["roll_flip"] > 1.0  # ... not elsewhere


def test_a_step_settles_without_chatter(design):
    """A 0.5 deg step at the mirror-mode pose: the scheduled servo settles with no force reversal; the
    fixed-gain servo limit-cycles there (reversals of some 160 N every period)."""
    q0 = np.array(POSES["mirror_mode"])
    target = q0 + np.radians([0.5, -0.5, 0.5])
    ref = np.tile(target, (1500, 1)), np.zeros((1500, 3)), np.zeros((1500, 3))
    r = closed_loop(design, tuned("kinematic", design, OMEGA), *ref, q0=q0)
    assert r.success
    assert chatter_fraction(r.command) == 0.0
    assert np.abs(r.q[-100:] - target).max() < 1e-7
    old = closed_loop(design, fixed_gain_servo(design, 100.0), *ref, q0=q0)
    assert chatter_fraction(old.command[500:]) > 0.5  # force reversals every period


# ---------------------------------------------------------------------------- the sentry scenario
def test_default_scenario(design):
    """Walking Tab. 2: acquired within a second in the reference's assembly mode (it was 22.8 s, in
    the mirror mode first), no chatter, RMS after acquisition no worse than before (0.054 mrad)."""
    sc = Scenario()
    ref = build_reference(design, sc)
    run = run_scenario("kinematic", sc, design=design, reference=ref)
    m = run.metrics
    assert run.status == "ok" and m["acquisition_time_s"] < 1.0
    assert m["chatter_fraction"] < CHATTER_LIMIT and m["chatter_fraction_run"] < CHATTER_LIMIT
    assert m["rms_pointing_error_mrad"] < 0.054
    assert m["force_limit_respected"] and m["speed_limit_respected"]
    after = run.t >= 1.0
    det, det_r = pw.jacobian_det(design, run.q[after]), pw.jacobian_det(design, ref.q[after])
    sure = np.abs(det_r) > 1e-5  # off the singular surface the reference crosses at t ~ 20 s
    assert np.all(np.sign(det[sure]) == np.sign(det_r[sure]))


TRACKS = {
    # a 6 m/s zigzag sprint at 18-25 m
    "sprint_zigzag": Track.from_waypoints([[25, 15], [18, 5], [25, -5], [18, -15], [25, -25]], 6.0),
    # a walk passing 3 m from the mount
    "near_pass": Track.from_waypoints([[10, 8], [4, 3], [3.0, -1], [6, -6]], 1.4),
}


@pytest.mark.parametrize("name", list(TRACKS))
def test_no_controller_chatters_on_other_tracks(design, name):
    sc = Scenario(track=TRACKS[name])
    ref = build_reference(design, sc)
    rms = {}
    for c in CONTROLLERS:
        m = run_scenario(c, sc, design=design, reference=ref).metrics
        assert m["status"] == "ok" and m["acquisition_time_s"] < 1.0, (c, m["acquisition_time_s"])
        assert m["chatter_fraction"] < CHATTER_LIMIT and m["chatter_fraction_run"] < CHATTER_LIMIT, \
            (c, m["chatter_fraction"], m["chatter_fraction_run"])
        assert m["force_limit_respected"] and m["speed_limit_respected"], c
        rms[c] = m["rms_pointing_error_mrad"]
    assert rms["kinematic"] < 1.05 * min(rms.values())  # with the best of them


# ---------------------------------------------------------------------------- noisy fixes (issue 10)
def test_fix_corrections_are_blended_in_smoothly():
    """Between fixes the aim goes from the previous fix's prediction to the new one along a quintic
    smootherstep: continuous where the raw estimate jumps, and the filter's own at each fix interval's end."""
    from parawrist.sentry.reference import _blend_fixes, kalman_track, noisy_fixes

    track = Track.from_waypoints([[20, -5], [20, 5]], 1.4)
    dt = 1e-3
    t = track.start + np.arange(int(track.duration / dt) + 1) * dt
    ft, fxy = noisy_fixes(track, rate=25.0, sigma=0.2, seed=3)
    kt = kalman_track(ft, fxy, t, sigma=0.2)
    xy = _blend_fixes(t, kt.position, kt.velocity, ft)
    raw = np.abs(np.diff(kt.position, axis=0)).max()
    smooth = np.abs(np.diff(xy, axis=0)).max()
    assert raw > 5e-3 and smooth < 0.2 * raw  # the 25 Hz jumps of the estimate are gone
    last = np.searchsorted(t, ft[2:-1], side="right") - 2  # the sample before each fix's arrival
    np.testing.assert_allclose(xy[last], kt.position[last], atol=1e-12)
    acc = np.diff(xy, 2, axis=0) / dt**2
    assert np.abs(acc).max() < 0.05 * (np.abs(np.diff(kt.position, 2, axis=0)).max() / dt**2)


@pytest.mark.parametrize("name", ["kinematic", "computed_torque"])
def test_noisy_fixes_no_longer_chatter(name):
    """Before the blend the reference's acceleration stepped at every fix: chatter 4.9 % for both."""
    m = run_scenario(name, Scenario(noise=0.2, fix_rate=25.0)).metrics
    assert m["acquisition_time_s"] < 1.0
    assert m["chatter_fraction"] < 0.1 * CHATTER_LIMIT
    assert m["rms_pointing_error_deg"] < 0.3  # the fixes' own noise: 0.29 deg (0.286 before the blend)
