"""Real sensing and actuation in the compiled closed loop (docs/realism.md): encoders, the estimator,
latency, force lag, friction, their reproducibility, and the sentry with all of them on."""

from __future__ import annotations

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import realism as kr
from parawrist._core.dynamics import new_dyn_work
from parawrist.control import closed_loop, tuned
from parawrist.dynamics.model import plant_record
from parawrist.kinematics.jacobian import jacobian_euler
from parawrist.sentry.scenario import DEFAULT_BANDWIDTH, Scenario, run_scenario, sentry_design
from parawrist.sim.realism import Realism
from parawrist.tolerances import FRICTION_V_EPS

DESIGN = sentry_design()
DT = 1e-3
#: A smooth reference away from singular poses (the controllers' nominal pose): 2 s, 0.05 rad at 1 Hz.
T = np.arange(2000) * DT
Q_NOM = np.array([0.3, -0.07, 0.5])
W1 = 2 * math.pi
Q_REF = Q_NOM + 0.05 * np.sin(W1 * T)[:, None] * np.array([1.0, 0.5, -1.0])
QD_REF = 0.05 * W1 * np.cos(W1 * T)[:, None] * np.array([1.0, 0.5, -1.0])
QDD_REF = -0.05 * W1 ** 2 * np.sin(W1 * T)[:, None] * np.array([1.0, 0.5, -1.0])


def _run(realism, name="pid", **kw):
    ctrl = tuned(name, DESIGN, DEFAULT_BANDWIDTH[name])
    return closed_loop(DESIGN, ctrl, Q_REF, QD_REF, QDD_REF, q0=Q_REF[0], realism=realism, **kw)


def test_ideal_realism_is_the_ideal_loop_bit_for_bit():
    a = _run(None)
    b = _run(Realism(seed=5, rate_bandwidth=123.0, compensate=True))
    for f in ("q", "qd", "legs", "command", "tau", "saturated"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert b.q_est is None and b.friction is None and b.ambiguous_steps == 0


@pytest.mark.parametrize("name", ["pid", "kinematic", "computed_torque"])
def test_the_realistic_loop_with_nothing_added_is_the_ideal_loop(name):
    """closed_loop sends an ideal Realism to the ideal loop; here the realistic loop itself runs with
    nothing added (no estimator, lag, friction or feedforward): the same run, bit for bit."""
    from parawrist._core import sim as ks
    from parawrist.control.loop import _real_loop

    ctrl = tuned(name, DESIGN, DEFAULT_BANDWIDTH[name])
    ideal = _run(None, name)
    law, pl = ctrl.pack(DESIGN), plant_record(DESIGN, None, name="plant")
    real = _real_loop(DESIGN, ctrl.name, law, pl, Realism(), Q_REF, QD_REF, QDD_REF, Q_REF[0].copy(), np.zeros(3),
                      1e-3, 1, ks.new_trace(Q_REF.shape[0]))[0]
    assert real.success and ideal.success
    for f in ("q", "qd", "legs", "command", "tau", "saturated"):
        np.testing.assert_array_equal(getattr(real, f), getattr(ideal, f), err_msg=f)


def test_estimator_error_within_the_encoder_bound():
    """RMS orientation error of the estimate against the truth, per axis, against the raw FK error
    of the readings, sigma_legs * sqrt(diag((J_q^T J_q)^-1)) with sigma_legs^2 = res^2 / 12 + noise^2."""
    rl = Realism.parse("encoders", seed=3)
    r = _run(rl)
    assert r.success
    n = r.n_periods
    err = r.q_est - r.q[:n]  # no latency: the estimate is of the current instant
    rms = np.sqrt(np.mean(err[100:] ** 2, axis=0))
    sig = math.sqrt(rl.encoder_resolution ** 2 / 12 + rl.encoder_noise ** 2)
    Jq = jacobian_euler(DESIGN, r.q[:n])
    raw = sig * np.sqrt(np.mean(np.diagonal(np.linalg.inv(np.einsum("nki,nkj->nij", Jq, Jq)), axis1=1, axis2=2),
                                axis=0))
    assert np.all(rms < raw), (rms, raw)  # the filter averages: below the raw FK scatter
    assert np.all(rms > 0.05 * raw), (rms, raw)  # and it does read noisy encoders
    # its rates: far below the ~sqrt(2) raw / dt of a difference of readings
    rms_v = np.sqrt(np.mean((r.qd_est - r.qd[:n])[100:] ** 2, axis=0))
    assert np.all(rms_v < 0.2 * math.sqrt(2) * raw / DT), rms_v
    assert r.ambiguous_steps == 0 and r.rejected_steps == 0  # far from the fold


def test_estimator_without_noise_tracks_the_truth():
    """Exact readings: the estimate is the truth to the FK tolerance (ESTIMATOR_FK_TOL, 1e-9 m, over
    J_q's ~0.05 m/rad: 2e-8 rad) and the midpoint prediction's O(dt^3) error, which the filter damps."""
    r = _run(Realism(estimate=True))
    n = r.n_periods
    assert np.max(np.abs(r.q_est - r.q[:n])) < 1e-7
    assert np.max(np.abs(r.qd_est - r.qd[:n])) < 1e-4
    assert np.sqrt(np.mean((r.q_est - r.q[:n]) ** 2)) < 2e-8


def test_readings_are_quantised_true_legs_plus_the_seeded_noise():
    rl = Realism.parse("encoders", seed=11)
    r = _run(rl)
    n = r.n_periods
    noise = np.random.default_rng(11).standard_normal((n, 3)) * rl.encoder_noise
    expect = np.floor(r.legs[:n] / 1e-6 + 0.5) * 1e-6 + noise
    np.testing.assert_allclose(r.readings, expect, rtol=0, atol=1e-15)


def test_latency_delays_the_readings_by_exactly_one_period():
    rl = Realism.parse("encoders+latency", seed=2)
    r = _run(rl)
    n = r.n_periods
    noise = np.random.default_rng(2).standard_normal((n, 3)) * rl.encoder_noise
    fresh = np.floor(r.legs[:n] / 1e-6 + 0.5) * 1e-6 + noise
    np.testing.assert_allclose(r.readings[1:], fresh[:-1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.readings[0], fresh[0], rtol=0, atol=1e-15)  # before the start: at rest
    # and the estimate compensates it: its error is of the order of the no-latency one
    err = np.sqrt(np.mean((r.q_est - r.q[:n])[100:] ** 2))
    assert err < 5e-6


def test_force_lag_step_response():
    """A 10 N step through the 2 ms lag: 63.2 % at 2 ms, exactly 1 - exp(-t / T) at every step."""
    plant = plant_record(DESIGN)
    act = kr.Act(estimate=False, resolution=0.0, latency=0, alpha=0.0, beta=0.0, reach_k=4.0, reach_floor=1e-9,
                 max_jump=0.05, trust_sv=0.01, lag=2e-3, coulomb=0.0, viscous=0.0, v_eps=FRICTION_V_EPS, ff=False)
    q, qd = Q_NOM.copy(), np.zeros(3)
    ws, rw = new_dyn_work(), np.zeros((kr.RW_ROWS, 3))
    cmd = np.array([10.0, -10.0, 5.0])
    h = 2.5e-4
    for k in range(1, 17):
        kr.rk4_real(plant, act, q, qd, cmd, h, 1, ws, rw)
        np.testing.assert_allclose(rw[kr.F_ST], cmd * (1 - math.exp(-k * h / 2e-3)), rtol=1e-14, atol=1e-14)
        if k == 8:  # 2 ms
            np.testing.assert_allclose(rw[kr.F_ST] / cmd, 1 - math.exp(-1.0), rtol=1e-14)
            assert abs(rw[kr.F_ST, 0] / cmd[0] - 0.632) < 1e-3


@pytest.mark.parametrize("v", [-0.2, -0.01, -1e-4, 0.0, 3e-3, 0.05, 0.4])
def test_friction_force_against_the_formula(v):
    out = np.empty(3)
    dd = np.array([v, -v, 2 * v])
    kr.leg_friction(dd, 5.0, 10.0, FRICTION_V_EPS, out)
    expect = -(5.0 * np.tanh(dd / FRICTION_V_EPS) + 10.0 * dd)
    np.testing.assert_allclose(out, expect, rtol=1e-15, atol=0)
    assert np.all(out * dd <= 0)  # it opposes the speed
    if abs(v) >= 0.05:  # five v_eps: the full Coulomb force (to 1 - tanh(5) = 1.8e-4) plus the viscous one
        np.testing.assert_allclose(np.abs(out[0]), 5.0 + 10.0 * abs(v), rtol=2e-4)


def test_friction_in_the_plant_and_recorded():
    r = _run(Realism(force_lag=2e-3, coulomb=5.0, viscous=10.0, compensate=False))
    assert r.success and r.friction is not None and r.q_est is None
    Jq = jacobian_euler(DESIGN, r.q[:-1])
    dd = np.einsum("nij,nj->ni", Jq, r.qd[:-1])  # leg speeds at the period starts
    moving = np.abs(dd) > 0.03  # >= 3 v_eps, and the speed changes little over a period
    assert moving.sum() > 100
    f = r.friction[moving]
    np.testing.assert_allclose(np.abs(f), 5.0 + 10.0 * np.abs(dd[moving]), rtol=0.05)
    assert np.all(f * dd[moving] < 0)
    # the recorded tau is the applied (lagged) force: it differs from the command, by the lag
    assert np.max(np.abs(r.tau - r.command)) > 1.0


def test_seeded_and_reproducible():
    rl = Realism.parse("encoders+friction+latency", seed=7)
    a, b = _run(rl), _run(rl)
    for f in ("q", "qd", "command", "tau", "q_est", "qd_est", "friction", "readings"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    c = _run(Realism.parse("encoders+friction+latency", seed=8))
    assert np.max(np.abs(c.q_est - a.q_est)) > 0


def test_friction_compensation_reduces_the_tracking_error_of_a_pd():
    """The fuzzy PD has no integrator: Coulomb friction leaves an error the feedforward removes."""
    comp = _run(Realism.parse("friction"), name="fuzzy_pd")  # compensated by default
    assert Realism.parse("friction").compensate
    plain = _run(Realism(force_lag=2e-3, coulomb=5.0, viscous=10.0, compensate=False), name="fuzzy_pd")
    e_plain = np.sqrt(np.mean((plain.q[500:-1] - Q_REF[500:]) ** 2))
    e_comp = np.sqrt(np.mean((comp.q[500:-1] - Q_REF[500:]) ** 2))
    assert e_comp < 0.5 * e_plain, (e_comp, e_plain)


def test_friction_compensation_is_the_formula_on_the_reference_leg_speeds():
    """Friction only, no estimator: the command with compensation minus the one without is, at the
    first period (same state, same controller state), 5 tanh(v_ref / v_eps) + 10 v_ref per leg."""
    on = _run(Realism.parse("friction"), name="pid")
    off = _run(Realism(force_lag=2e-3, coulomb=5.0, viscous=10.0, compensate=False), name="pid")
    vr = jacobian_euler(DESIGN, Q_REF[0]) @ QD_REF[0]
    np.testing.assert_allclose(on.command[0] - off.command[0], 5.0 * np.tanh(vr / FRICTION_V_EPS) + 10.0 * vr,
                               rtol=1e-9, atol=1e-9)


def test_tracker_gains_double_pole():
    a, b = Realism(rate_bandwidth=400.0).tracker_gains(1e-3)
    p = math.exp(-0.4)
    # z^2 - (2 - a - b) z + (1 - a) = (z - p)^2
    assert abs((2 - a - b) - 2 * p) < 1e-15 and abs((1 - a) - p * p) < 1e-15
    with pytest.raises(ValueError, match="rate_bandwidth"):
        Realism(rate_bandwidth=0.0)
    with pytest.raises(ValueError, match="compensate"):
        Realism(compensate=1)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["kinematic", "pid", "fuzzy_pd", "fuzzy_smc", "computed_torque"])
def test_sentry_with_all_realism_options(name):
    run = run_scenario(name, Scenario(realism="encoders+friction+latency"))
    assert run.status == "ok"
    m = run.metrics
    assert m["chatter_fraction"] < 0.01
    assert m["stroke_respected"] if "stroke_respected" in m else True


def test_sentry_start_on_the_fold_is_flagged():
    """The sentry starts at (0.01, 0, 0), on the singular set of a delta = 0 design: the estimator's
    first steps are ambiguous (and counted), and its estimate stays on the true branch."""
    ctrl = tuned("pid", DESIGN, DEFAULT_BANDWIDTH["pid"])
    q0 = np.array([0.01, 0.0, 0.0])
    n = 600
    ref = np.tile(q0, (n, 1))
    r = closed_loop(DESIGN, ctrl, ref, np.zeros((n, 3)), np.zeros((n, 3)), q0=q0,
                    realism=Realism.parse("encoders+latency", seed=1))
    assert r.success
    assert r.ambiguous_steps > 0
    assert np.max(np.abs(r.q_est - r.q[:n])) < 1e-3
    assert pw.jacobian_det(DESIGN, r.q[-1]) * pw.jacobian_det(DESIGN, r.q_est[-1]) >= 0
