"""Controllers in the closed loop: hold at rest, track a step, respect the limits; the loop is its
controller's steps on the open-loop simulator.  (Each step term by term: test_controller_steps.py.)"""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core.loop import SATURATED
from parawrist.control import (
    CONTROLLERS,
    PID,
    ComputedTorque,
    FuzzyPD,
    FuzzySMC,
    LegServo,
    closed_loop,
    tuned,
)
from parawrist.sentry.scenario import sentry_design
from parawrist.sim import simulate

DT = 1e-3
POSE = np.array([0.3, -0.05, 0.5])  # well conditioned, inside the stroke


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def _const(q, n):
    return np.tile(q, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_holds_the_plant_at_rest(design, name):
    ctrl = tuned(name, design, 40.0)
    n = 2000
    r = closed_loop(design, ctrl, *_const(POSE, n), q0=POSE)
    assert r.success, r.message
    err = np.abs(r.q - POSE).max(axis=1)
    assert err.max() < math.radians(0.2)  # a brief sag under gravity, then held
    # the paper's fuzzy controllers have no integral action: a static error under gravity remains
    fuzzy = name in ("fuzzy_pd", "fuzzy_smc")
    assert err[-200:].max() < (math.radians(0.15) if fuzzy else math.radians(0.01))
    assert np.abs(r.qd[-1]).max() < 1e-3


@pytest.mark.parametrize("name", CONTROLLERS)
def test_tracks_a_step(design, name):
    ctrl = tuned(name, design, 40.0)
    n = 1500
    target = POSE + np.radians([0.0, 2.0, 3.0])
    r = closed_loop(design, ctrl, *_const(target, n), q0=POSE)
    assert r.success, r.message
    final = np.abs(r.q[-300:] - target).max()
    assert final < math.radians(0.15 if name in ("fuzzy_pd", "fuzzy_smc") else 0.05), np.degrees(final)
    assert np.abs(r.tau).max() <= design.max_force
    speeds = np.abs(np.einsum("nij,nj->ni", pw.jacobian_euler(design, r.q), r.qd))
    assert speeds.max() <= design.max_speed


def test_pid_integral_removes_the_offset_fuzzy_pd_keeps_it(design):
    # Under gravity a PD (the paper's fuzzy PD has no integral) keeps a small static error; the PID does not.
    q = POSE + [0.0, 0.15, 0.0]
    r_pid = closed_loop(design, tuned("pid", design, 40.0), *_const(q, 3000), q0=q)
    r_fpd = closed_loop(design, tuned("fuzzy_pd", design, 40.0), *_const(q, 3000), q0=q)
    e_pid = np.abs(r_pid.q[-1] - q).max()
    e_fpd = np.abs(r_fpd.q[-1] - q).max()
    assert e_pid < 1e-6 < e_fpd


def test_saturation_and_anti_windup(design):
    # A large step saturates the legs; the integrator must not wind up (small overshoot after).
    ctrl = tuned("pid", design, 40.0)
    target = POSE + np.radians([0.0, 0.0, 20.0])
    r = closed_loop(design, ctrl, *_const(target, 2000), q0=POSE)
    assert r.saturated.any()
    overshoot = (r.q[:, 2] - target[2]).max()
    assert overshoot < 0.25 * math.radians(20.0)
    assert abs(r.q[-1, 2] - target[2]) < math.radians(0.01)
    assert np.abs(r.command).max() <= design.max_force


@pytest.mark.parametrize("name", ["pid", "computed_torque"])
def test_closed_loop_is_its_steps_on_the_open_loop_plant(design, name):
    # The loop's wiring, checked against two other paths: the Python step (fed the loop's own
    # states, reference sample k with state k, the state carried) must give the loop's commands,
    # and the open-loop simulator (run_series) driven by those commands must give its states.
    ctrl = tuned(name, design, 30.0)
    n = 60
    qr = POSE + np.radians([0.5, -0.5, 1.0]) * np.linspace(0.0, 1.0, n)[:, None]
    qdr = np.gradient(qr, DT, axis=0)
    qddr = np.gradient(qdr, DT, axis=0)
    r = closed_loop(design, ctrl, qr, qdr, qddr, q0=POSE)
    assert r.success and r.q.shape == (n + 1, 3) and r.command.shape == (n, 3)
    st = ctrl.init_state()
    for k in range(n):
        tau, st = ctrl.step(design, st, r.q[k], r.qd[k], (qr[k], qdr[k], qddr[k]), DT)
        np.testing.assert_array_equal(tau, r.command[k])
        assert bool(st[SATURATED] > 0.5) == r.saturated[k]
    sim = simulate(design, POSE, np.zeros(3), r.command, n * DT)
    np.testing.assert_array_equal(sim.q, r.q)
    np.testing.assert_array_equal(sim.tau, r.tau)
    np.testing.assert_array_equal(sim.legs, r.legs)


def test_a_failed_run_is_reported_not_raised(design):
    # A step far outside the stroke on a plant 20 times lighter than the controller's model (the stroke
    # guard, which brakes by that model, then brakes far too late): the loop stops at the state that left it.
    r = closed_loop(design, tuned("computed_torque", design, 60.0), *_const(POSE + [0.0, 0.9, 0.0], 3000), q0=POSE,
                    plant=pw.mass_model(design).scaled(0.05))
    assert not r.success and "stroke" in r.message
    m = r.n_periods
    assert r.q.shape == (m + 1, 3) and r.command.shape == (m, 3) and m < 3000
    lo, hi = design.stroke
    assert np.any((r.legs[-1] < lo) | (r.legs[-1] > hi))


def test_computed_torque_with_a_wrong_model_still_tracks(design):
    wrong = pw.mass_model(design).scaled(1.2)
    ctrl = ComputedTorque(kp=(4800.0,) * 3, kd=(120.0,) * 3, ki=(64000.0,) * 3, model=wrong)
    target = POSE + np.radians([1.0, -1.0, 2.0])
    r = closed_loop(design, ctrl, *_const(target, 1500), q0=POSE)
    assert np.abs(r.q[-200:] - target).max() < math.radians(0.01)


def test_tuning_rules(design):
    M = pw.mass_matrix(design, (0.3, -0.07, 0.5))
    pid = tuned("pid", design, 10.0)
    np.testing.assert_allclose(pid.kp, 3 * np.diag(M) * 100.0)
    np.testing.assert_allclose(pid.ki, np.diag(M) * 1000.0)
    ct = tuned("computed_torque", design, 10.0)
    assert ct.kp == (300.0,) * 3 and ct.kd == (30.0,) * 3
    smc = tuned("fuzzy_smc", design, 10.0)
    assert smc.lam == (10.0,) * 3
    # the fuzzy PD reproduces the PD's small-signal gains
    fpd = tuned("fuzzy_pd", design, 10.0)
    sys2 = fpd.system()
    h = 1e-4
    kp_eff = fpd.out_gain[0] * (sys2.evaluate(h / fpd.e_scale[0], 0.0) - sys2.evaluate(-h / fpd.e_scale[0], 0.0)) / (2 * h)
    assert kp_eff == pytest.approx(pid.kp[0], rel=5e-3)


def test_bad_controller_options(design):
    with pytest.raises(ValueError, match="kp"):
        PID(kp=(-1.0, 0.0, 0.0)).pack(design)
    with pytest.raises(ValueError, match="e_scale"):
        FuzzyPD(e_scale=(0.0, 1.0, 1.0)).pack(design)
    with pytest.raises(ValueError, match="lam"):
        FuzzySMC(lam=(0.0, 1.0, 1.0)).pack(design)
    with pytest.raises(ValueError, match="kp"):
        LegServo(kp=float("nan")).pack(design)
    with pytest.raises(ValueError, match="unknown"):
        tuned("lqr", design, 10.0)
    with pytest.raises(ValueError, match="omega"):
        tuned("pid", design, -1.0)
    with pytest.raises(ValueError, match="whole multiple"):
        closed_loop(design, PID(), *_const(POSE, 10), control_dt=1e-3, physics_dt=3e-4)
    with pytest.raises(ValueError, match="q_ref"):
        closed_loop(design, PID(), np.zeros((10, 3)), np.zeros((9, 3)), np.zeros((10, 3)))
