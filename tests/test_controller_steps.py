"""Each controller's compiled step, term by term against hand-computed values (as simple-pid tests do).

The step is called directly (``parawrist._core.loop.controller_step``) with the records the closed
loop uses; the expected values come from independent NumPy paths: the Euler-rate Jacobian of
:func:`parawrist.jacobian_euler`, IK, the fuzzy systems' pure-NumPy ``explain`` and the Euler-Lagrange
terms of Eq. 18.  With ``damping = 0`` the force map is the exact ``J_q^-T u``.
"""

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import loop as kl
from parawrist.control import PID, ComputedTorque, FuzzyPD, FuzzySMC, LegServo
from parawrist.dynamics.model import plant_record
from parawrist.sentry.scenario import sentry_design
from parawrist.tolerances import BRAKE_FULL, GUARD, STABILITY_EVERY, STABILITY_FLOOR, STABILITY_LIMIT

DT = 1e-3
Q = np.array([0.3, -0.05, 0.5])  # well conditioned, inside the stroke
QR = Q + np.array([0.01, -0.02, 0.015])
QDR = np.array([0.2, -0.1, 0.05])
QDDR = np.array([1.0, -2.0, 0.5])


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def _step(ctrl, design, st, q=Q, qd=(0.0, 0.0, 0.0), ref=(QR, QDR, QDDR), fmax=1e6, vmax=1e6):
    """One compiled step on a plant with (by default) no force or speed limit in reach."""
    plant = plant_record(design)._replace(fmax=fmax, vmax=vmax)
    st = np.array(st, dtype=float)
    tau = np.empty(3)
    kl.controller_step(ctrl.pack(design), plant, st, np.array(q, float), np.array(qd, float),
                       *(np.array(x, float) for x in ref), DT, kl.new_ctrl_work(), tau)
    return tau, st


def _legs_of(design, u, q=Q):
    """The exact J_q^-T u (N) for a generalised force u (N m)."""
    return np.linalg.solve(pw.jacobian_euler(design, q).T, u)


def _scale(ctrl, design, q=Q):
    """The stability schedule's factor on an Euler-angle law's output (``_core.loop.stability_scale``),
    from NumPy: ``min(1, STABILITY_LIMIT / (dt lambda_max(M^-1 K)))``, M by :func:`parawrist.mass_matrix`."""
    k = np.asarray(ctrl.pack(design).kd_eff)
    lam = DT * np.abs(np.linalg.eigvals(np.linalg.solve(pw.mass_matrix(design, np.asarray(q, float)), np.diag(k)))).max()
    return 1.0 if lam <= STABILITY_LIMIT else max(STABILITY_LIMIT / lam, STABILITY_FLOOR)


def _state(integrator=(0.0, 0.0, 0.0), saturated=False):
    st = np.zeros(kl.STATE_SIZE)
    st[:3] = integrator
    st[kl.SATURATED] = 1.0 if saturated else 0.0
    return st


KP, KD, KI, IL = (10.0, 20.0, 30.0), (1.0, 2.0, 3.0), (100.0, 200.0, 300.0), (0.05, 0.05, 0.05)


def test_pid_step_term_by_term(design):
    i0 = np.array([0.01, -0.02, 0.0])
    tau, st = _step(PID(kp=KP, kd=KD, ki=KI, i_limit=IL, damping=0.0), design, _state(i0), qd=[0.1, 0.0, -0.1])
    e, ed = QR - Q, QDR - np.array([0.1, 0.0, -0.1])
    integ = i0 + e * DT  # inside the clamp
    u = np.multiply(KP, e) + np.multiply(KD, ed) + np.multiply(KI, integ)
    np.testing.assert_allclose(st[:3], integ, rtol=0, atol=1e-16)
    assert st[kl.SATURATED] == 0.0
    np.testing.assert_allclose(tau, _legs_of(design, u), rtol=1e-12, atol=1e-12)


def test_the_stability_schedule_scales_a_fast_euler_law_and_recomputes_every_10_steps(design):
    pid = PID(kp=KP, kd=(40.0, 40.0, 60.0), ki=KI, i_limit=IL, damping=0.0)  # dt kd / m ~ 3 at this pose
    e, ed = QR - Q, QDR
    u = np.multiply(KP, e) + np.multiply(pid.kd, ed) + np.multiply(KI, e * DT)
    sc = _scale(pid, design)
    assert STABILITY_FLOOR < sc < 0.5
    tau, st = _step(pid, design, _state())
    np.testing.assert_allclose(tau, _legs_of(design, sc * u), rtol=1e-10, atol=1e-12)
    assert st[kl.STAB_SCALE] == pytest.approx(sc, rel=1e-10) and st[kl.STAB_COUNT] == STABILITY_EVERY - 1
    # the next step keeps the factor (counting down), even at another pose
    q2 = Q + np.array([0.0, -0.6, 0.0])
    _, st2 = _step(pid, design, st, q=q2)
    assert st2[kl.STAB_SCALE] == st[kl.STAB_SCALE] and st2[kl.STAB_COUNT] == STABILITY_EVERY - 2
    # slow gains are not touched: the law as written (the tuned sentry gains stay below the limit)
    assert _scale(PID(kp=KP, kd=KD, ki=KI, i_limit=IL, damping=0.0), design) == 1.0


def test_pid_anti_windup_holds_the_integrator_after_a_saturated_command(design):
    i0 = np.array([0.01, -0.02, 0.03])
    tau, st = _step(PID(kp=KP, kd=KD, ki=KI, i_limit=IL, damping=0.0), design, _state(i0, saturated=True))
    np.testing.assert_array_equal(st[:3], i0)  # conditional integration: no update
    u = np.multiply(KP, QR - Q) + np.multiply(KD, QDR) + np.multiply(KI, i0)
    np.testing.assert_allclose(tau, _legs_of(design, u), rtol=1e-12, atol=1e-12)
    assert st[kl.SATURATED] == 0.0  # this command was not saturated: the flag clears


def test_pid_integrator_is_clamped(design):
    i0 = np.array([0.0499995, -0.0499995, 0.0])
    e = QR - Q  # (0.01, -0.02, 0.015): the first two overshoot the clamp by e * dt
    _, st = _step(PID(kp=KP, kd=KD, ki=KI, i_limit=IL, damping=0.0), design, _state(i0))
    np.testing.assert_allclose(st[:3], [0.05, -0.05, e[2] * DT], rtol=0, atol=1e-16)


def test_saturation_scales_the_command_and_keeps_its_direction(design):
    ctrl = PID(kp=(1e4,) * 3, kd=(0.0,) * 3, ki=(0.0,) * 3, damping=0.0)
    free, _ = _step(ctrl, design, _state())
    fmax = 0.25 * np.abs(free).max()
    tau, st = _step(ctrl, design, _state(), fmax=fmax)
    np.testing.assert_allclose(tau, free * fmax / np.abs(free).max(), rtol=1e-14, atol=1e-12)
    assert np.abs(tau).max() <= fmax and st[kl.SATURATED] == 1.0
    # and the next step holds the integrator
    ctrl_i = PID(kp=(1e4,) * 3, kd=(0.0,) * 3, ki=(1.0,) * 3, damping=0.0)
    _, st2 = _step(ctrl_i, design, st, fmax=fmax)
    np.testing.assert_array_equal(st2[:3], st[:3])


def test_kinematic_step_term_by_term(design):
    kp, kd, ki, il = 2.0e4, 300.0, 1.0e5, 1e-3
    qd = np.array([0.05, -0.02, 0.03])
    i0 = np.array([1e-5, -2e-5, 0.0])
    tau, st = _step(LegServo(kp=kp, kd=kd, ki=ki, i_limit=il), design, _state(i0), qd=qd)
    d, dr = pw.ik(design, Q), pw.ik(design, QR)
    dd, ddr = pw.jacobian_euler(design, Q) @ qd, pw.jacobian_euler(design, QR) @ QDR
    integ = np.clip(i0 + (dr - d) * DT, -il, il)
    np.testing.assert_allclose(st[:3], integ, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(tau, kp * (dr - d) + kd * (ddr - dd) + ki * integ, rtol=1e-10, atol=1e-9)


def test_fuzzy_pd_step_term_by_term(design):
    es, des, g = (0.02, 0.03, 0.05), (0.5, 0.4, 0.3), (2.0, 3.0, 4.0)
    ctrl = FuzzyPD(e_scale=es, de_scale=des, out_gain=g, damping=0.0)
    qd = np.array([0.1, 0.2, -0.1])
    tau, st = _step(ctrl, design, _state(), qd=qd)
    e, ed = QR - Q, QDR - qd
    fis = ctrl.system()
    u = [g[i] * fis.explain(np.clip(e[i] / es[i], -1, 1), np.clip(ed[i] / des[i], -1, 1))["u"] for i in range(3)]
    assert np.all(np.abs(u) > 0.1)  # the rules fired
    sc = _scale(ctrl, design)
    assert 0.5 < sc < 1.0  # these gains are fast enough at this pose for the schedule to act
    np.testing.assert_allclose(tau, _legs_of(design, np.multiply(sc, u)), rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(st[:3], 0.0)  # no integral action


def test_fuzzy_smc_step_term_by_term(design):
    lam, vs, g = (20.0, 10.0, 5.0), (0.5, 0.6, 0.7), (2.0, 3.0, 4.0)
    ctrl = FuzzySMC(lam=lam, v_scale=vs, out_gain=g, damping=0.0)
    qd = np.array([0.1, 0.2, -0.1])
    tau, _ = _step(ctrl, design, _state(), qd=qd)
    v = (QDR - qd) + np.multiply(lam, QR - Q)
    fis = ctrl.system()
    u = [g[i] * fis.explain(np.clip(v[i] / vs[i], -1, 1))["u"] for i in range(3)]
    np.testing.assert_allclose(tau, _legs_of(design, np.multiply(_scale(ctrl, design), u)), rtol=1e-10, atol=1e-12)


def test_computed_torque_step_uses_its_own_model(design):
    model = pw.mass_model(design).scaled(1.3)
    kp, kd, ki = (1600.0, 900.0, 400.0), (80.0, 60.0, 40.0), (500.0, 0.0, 100.0)
    ctrl = ComputedTorque(kp=kp, kd=kd, ki=ki, model=model, damping=0.0)
    qd = np.array([0.3, -0.2, 0.4])
    i0 = np.array([1e-3, 0.0, -2e-3])
    tau, st = _step(ctrl, design, _state(i0), qd=qd)
    e, ed = QR - Q, QDR - qd
    integ = i0 + e * DT
    np.testing.assert_allclose(st[:3], integ, rtol=0, atol=1e-16)
    v = QDDR + np.multiply(kd, ed) + np.multiply(kp, e) + np.multiply(ki, integ)
    terms = pw.euler_lagrange(design, Q, qd, bodies=model)  # Eq. 18 in NumPy, complex-step C
    u = terms.M @ v + terms.C @ qd + terms.K
    np.testing.assert_allclose(tau, _legs_of(design, u), rtol=1e-9, atol=1e-9)
    # the plant's bodies do not enter: the default model gives another command
    tau_nominal, _ = _step(ComputedTorque(kp=kp, kd=kd, ki=ki, damping=0.0), design, _state(i0), qd=qd)
    assert np.abs(tau_nominal - tau).max() > 1e-3


def test_map_to_legs_is_least_squares(rng):
    A, y = np.empty((3, 3)), np.empty(3)
    for _ in range(20):
        Jq = rng.standard_normal((3, 3)) * 0.05 + np.diag([0.1, 0.08, 0.12])
        u = rng.standard_normal(3)
        tau = np.empty(3)
        kl.map_to_legs(Jq, u, 0.0, tau, A, y)  # exact: J_q^T tau = u
        np.testing.assert_allclose(tau, np.linalg.lstsq(Jq.T, u, rcond=None)[0], rtol=1e-10, atol=1e-12)
        lam = 2e-2  # damped: min |J_q^T tau - u|^2 + lam^2 |tau|^2
        kl.map_to_legs(Jq, u, lam, tau, A, y)
        ref = np.linalg.lstsq(np.vstack([Jq.T, lam * np.eye(3)]), np.concatenate([u, np.zeros(3)]), rcond=None)[0]
        np.testing.assert_allclose(tau, ref, rtol=1e-10, atol=1e-12)


@pytest.fixture
def rng():
    return np.random.default_rng(8)


FMAX, VMAX = 100.0, 0.5


def _guard(tau, dd):
    t = np.array(tau, dtype=float)
    changed = kl.speed_guard(t, np.array(dd, dtype=float), FMAX, VMAX)
    return t, changed


def test_speed_guard_leaves_slow_legs_alone():
    tau = [30.0, -40.0, 50.0]
    t, changed = _guard(tau, [GUARD * VMAX, -GUARD * VMAX, 0.1])
    assert not changed
    np.testing.assert_array_equal(t, tau)


def test_speed_guard_scales_and_brakes_above_the_guard():
    frac = 0.5 * (GUARD + BRAKE_FULL)  # half-way between the guard and full braking
    dd = [frac * VMAX, 0.1, -0.2]
    t, changed = _guard([30.0, -40.0, 50.0], dd)
    assert changed
    scale = (BRAKE_FULL - frac) / (BRAKE_FULL - GUARD)  # 0.5
    brake = FMAX * (frac - GUARD) / (BRAKE_FULL - GUARD)  # half the force, against the motion
    np.testing.assert_allclose(t, [30.0 * scale - brake, -40.0 * scale, 50.0 * scale], rtol=1e-14)
    # a leg moving the other way brakes the other way
    t, _ = _guard([30.0, -40.0, 50.0], [-frac * VMAX, 0.1, -0.2])
    np.testing.assert_allclose(t[0], 30.0 * scale + brake, rtol=1e-14)


def test_speed_guard_brakes_fully_at_brake_full():
    for over in (1.0, 1.2):
        t, changed = _guard([30.0, -40.0, 50.0], [0.1, over * BRAKE_FULL * VMAX, 0.2])
        assert changed
        np.testing.assert_allclose(t, [0.0, -FMAX, 0.0], atol=1e-12)


@pytest.mark.parametrize("state", [np.zeros(4), np.zeros(kl.STATE_SIZE + 1), np.full(kl.STATE_SIZE, np.nan)])
def test_a_step_refuses_a_state_of_the_wrong_size(design, state):
    # the compiled step indexes the state without bounds checks (a short one was overrun: heap corruption)
    with pytest.raises(ValueError, match=r"^state: expected the \(9,\) finite state"):
        PID().step(design, state, Q, np.zeros(3), (QR, QDR, QDDR), DT)
