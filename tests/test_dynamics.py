"""Dynamics: mass model, virtual-work inverse dynamics, Eq. 18, forward dynamics, simulation, MuJoCo."""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist import dynamics as D
from parawrist.sim import simulate, simulate_ivp


def _states(rng, n, span=0.3):
    q = rng.uniform(-span, span, (n, 3))
    return q, rng.normal(0, 1.0, (n, 3)), rng.normal(0, 3.0, (n, 3)), rng.normal(0, 20.0, (n, 3))


# ---------------------------------------------------------------- mass model
def test_tube_and_platform_mass_properties(optimized):
    bm = pw.mass_model(optimized)
    # hand computation: aluminium tube, 1.3/1.5 cm radii, 16.866 cm
    m1 = 2700 * math.pi * (0.015**2 - 0.013**2) * 0.16866
    assert bm.cylinder.mass == pytest.approx(m1, rel=1e-14)
    assert bm.cylinder.inertia_transverse == pytest.approx(m1 * (3 * (0.015**2 + 0.013**2) + 0.16866**2) / 12)
    m2 = 2700 * math.pi * (0.0125**2 - 0.010**2) * 0.16866
    assert bm.piston.mass == pytest.approx(m2, rel=1e-14)
    md = 2700 * math.pi * 0.1354**2 * 0.010
    assert bm.platform_mass == pytest.approx(md + 0.5)
    np.testing.assert_allclose(bm.platform_com, [0, 0, 0.5 * 0.05 / (md + 0.5)])
    Ixx = md * (3 * 0.1354**2 + 0.01**2) / 12 + 0.5 * 0.05**2
    assert bm.platform_inertia[0][0] == pytest.approx(Ixx)
    assert bm.platform_inertia[2][2] == pytest.approx(0.5 * md * 0.1354**2)
    s = bm.scaled(1.2)
    assert s.platform_mass == pytest.approx(1.2 * bm.platform_mass)
    assert s.piston.inertia_transverse == pytest.approx(1.2 * bm.piston.inertia_transverse)
    with pytest.raises(ValueError, match="scale"):
        bm.scaled(0.0)


# ---------------------------------------------------------------- identities
def test_inverse_of_forward_dynamics(optimized, rng):
    q, qd, _, tau = _states(rng, 200)
    qdd = pw.forward_dynamics(optimized, q, qd, tau)
    tau2 = pw.inverse_dynamics(optimized, q, qd, qdd)
    np.testing.assert_allclose(tau2, tau, rtol=1e-9, atol=1e-9 * np.abs(tau).max())
    qdd2 = pw.forward_dynamics(optimized, q, qd, pw.inverse_dynamics(optimized, q, qd, qdd))
    np.testing.assert_allclose(qdd2, qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())


def test_euler_lagrange_form_matches_virtual_work(optimized, rng):
    q, qd, qdd, _ = _states(rng, 50)
    T = pw.euler_lagrange(optimized, q, qd)
    tau = pw.inverse_dynamics(optimized, q, qd, qdd)
    lhs = np.einsum("...ij,...j->...i", T.M, qdd) + np.einsum("...ij,...j->...i", T.C, qd) + T.K
    rhs = np.einsum("...ji,...j->...i", T.J_q, tau)
    np.testing.assert_allclose(lhs, rhs, atol=1e-10 * np.abs(rhs).max())
    np.testing.assert_allclose(T.J_q, pw.jacobian_euler(optimized, q), atol=1e-15)


def test_mass_matrix_spd_and_skew_property(optimized, rng):
    q, qd, _, _ = _states(rng, 50)
    M = pw.mass_matrix(optimized, q)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-15)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    C = D.coriolis_matrix(optimized, q, qd)
    eps = 1e-6
    Mdot = (pw.mass_matrix(optimized, q + eps * qd) - pw.mass_matrix(optimized, q - eps * qd)) / (2 * eps)
    S = Mdot - 2 * C
    np.testing.assert_allclose(S, -np.swapaxes(S, -1, -2), atol=1e-8 * np.abs(Mdot).max())
    T = D.kinetic_energy(optimized, q, qd)
    assert np.all(T > 0)


def test_gravity_term_is_the_gradient_of_the_potential(optimized, rng):
    q = rng.uniform(-0.3, 0.3, (20, 3))
    K = D.gravity_vector(optimized, q)
    eps = 1e-6
    grad = np.stack([(D.potential_energy(optimized, q + eps * e) - D.potential_energy(optimized, q - eps * e))
                     / (2 * eps) for e in np.eye(3)], -1)
    np.testing.assert_allclose(K, grad, atol=1e-8)


def test_static_hold_against_gravity(optimized):
    # At rest, the forces that hold the platform balance gravity: J_q^T tau = K.
    q = np.array([0.1, -0.05, 0.2])
    tau = pw.inverse_dynamics(optimized, q, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(pw.forward_dynamics(optimized, q, np.zeros(3), tau), 0.0, atol=1e-10)
    inverted = optimized.replace(gravity=(0, 0, 9.81))
    np.testing.assert_allclose(pw.inverse_dynamics(inverted, q, np.zeros(3), np.zeros(3)), -tau, rtol=1e-12)


def test_wrench_terms(optimized, rng):
    q, qd, qdd, _ = _states(rng, 5)
    w = pw.inverse_dynamics_wrenches(optimized, q, qd, qdd)
    J = pw.jacobian(optimized, q)
    np.testing.assert_allclose(np.einsum("...ji,...j->...i", J, w.tau), w.generalized, atol=1e-10)
    assert w.cylinder_force.shape == (5, 3, 3) and w.platform.shape == (5, 3)


# ---------------------------------------------------------------- energy and the integrator
@pytest.mark.parametrize("gravity", [(0.0, 0.0, 0.0), (0.0, 0.0, 9.81)])
def test_free_motion_conserves_energy(optimized, gravity):
    d = optimized.replace(gravity=gravity)
    q0, qd0 = np.array([0.05, 0.1, -0.1]), np.array([0.3, -0.2, 0.4])
    r = simulate(d, q0, qd0, None, 2.0, physics_dt=1e-4, control_dt=1e-3, check_stroke=False)
    E = D.kinetic_energy(d, r.q, r.qd) + D.potential_energy(d, r.q)
    scale = np.abs(D.kinetic_energy(d, r.q, r.qd)).max() + np.abs(D.potential_energy(d, r.q)).max()
    assert np.abs(E - E[0]).max() <= 1e-8 * scale
    assert np.ptp(r.q[:, 2]) > 0.3  # it really moved


def test_rk4_matches_solve_ivp(optimized):
    # Constant forces (so the zero-order hold is exact) from a tilted pose, with gravity.
    tau = np.array([2.0, -1.0, 1.5])
    q0, qd0 = np.array([0.05, 0.1, -0.05]), np.array([0.2, 0.0, -0.1])
    ref = simulate_ivp(optimized, q0, qd0, lambda t, q, v: tau, 0.5, t_eval=np.linspace(0, 0.5, 501))
    r = simulate(optimized, q0, qd0, np.tile(tau, (500, 1)), 0.5, physics_dt=2.5e-4, control_dt=1e-3,
                 limits=False, check_stroke=False)
    assert np.ptp(r.q, axis=0).max() > 0.05
    np.testing.assert_allclose(r.q, ref.y[:3].T, atol=1e-9)
    np.testing.assert_allclose(r.qd, ref.y[3:].T, atol=1e-8)


def test_actuator_limits(optimized):
    q0 = np.zeros(3) + [0.01, 0, 0]
    r = simulate(optimized, q0, np.zeros(3), lambda t, q, v: np.array([500.0, -500.0, 0.0]), 0.05,
                 check_stroke=False)
    assert np.abs(r.tau).max() <= optimized.max_force + 1e-9
    speeds = np.diff(r.legs, axis=0) / np.diff(r.t)[:, None]
    # The envelope gives no force in the direction of motion at max speed; loads through the
    # mechanism (gravity, the other legs) may still back-drive a leg a little faster.
    assert np.abs(speeds).max() <= optimized.max_speed * 1.05
    fast = np.abs(speeds) > optimized.max_speed
    assert fast.any() and np.all(r.tau[fast] * speeds[fast] <= 1e-9)
    assert np.abs(speeds[:, :2]).max() > 0.45  # the legs did reach the limit


def test_simulation_options_are_checked(optimized):
    with pytest.raises(ValueError, match="whole multiple"):
        simulate(optimized, np.zeros(3), np.zeros(3), None, 0.1, physics_dt=3e-4, control_dt=1e-3)
    with pytest.raises(ValueError, match="control"):
        simulate(optimized, np.zeros(3), np.zeros(3), np.zeros((5, 3)), 0.1)



@pytest.mark.parametrize("as_series", [False, True])
def test_leaving_the_stroke_ends_the_run(optimized, as_series):
    # A failure is reported in the result, the same way by both paths: the arrays end at the
    # state that left the stroke, n_periods + 1 states and n_periods commands.
    push = np.array([100.0, 100.0, 100.0])
    control = np.tile(push, (1000, 1)) if as_series else (lambda t, q, v: push)
    r = simulate(optimized, [0.01, 0, 0], np.zeros(3), control, 1.0)
    assert not r.success and "stroke" in r.message
    m = r.n_periods
    assert 0 < m < 1000
    assert r.q.shape == r.qd.shape == r.legs.shape == (m + 1, 3) and r.t.shape == (m + 1,)
    assert r.command.shape == r.tau.shape == (m, 3) and r.saturated.shape == (m,)
    lo, hi = optimized.stroke
    assert np.any((r.legs[-1] < lo) | (r.legs[-1] > hi))
    assert np.all((r.legs[:-1] >= lo) & (r.legs[:-1] <= hi))
    np.testing.assert_allclose(r.legs, pw.ik(optimized, r.q), atol=1e-14)
    ok = simulate(optimized, [0.01, 0, 0], np.zeros(3), control, 1.0, check_stroke=False)
    assert ok.success and ok.message == "ok" and ok.q.shape == (1001, 3)
    np.testing.assert_array_equal(ok.q[:m + 1], r.q)  # the same trajectory up to the failure


# ---------------------------------------------------------------- bad states
def test_bad_states_raise(optimized):
    with pytest.raises(ValueError, match="qd"):
        pw.forward_dynamics(optimized, np.zeros(3), [np.nan, 0, 0], np.zeros(3))
    with pytest.raises(pw.UnreachableError, match="stroke"):
        pw.forward_dynamics(optimized, [0, 0.9, 0], np.zeros(3), np.zeros(3))
    with pytest.raises(pw.SingularPoseError, match="pitch"):
        pw.mass_matrix(optimized, [0, math.pi / 2, 0])
    with pytest.raises(pw.SingularPoseError, match="singular"):
        pw.inverse_dynamics(optimized, [0.0, 0.1, 0.0], np.zeros(3), np.zeros(3))  # roll = yaw = 0
    with pytest.raises(ValueError, match="tau"):
        pw.forward_dynamics(optimized, np.zeros(3), np.zeros(3), [1, 2])


# ---------------------------------------------------------------- the paper's simplified model (§8)
def test_simplified_model_reduces_to_the_full_one_with_massless_legs(optimized, rng):
    from dataclasses import replace

    bm = pw.mass_model(optimized)
    light = replace(bm, cylinder=D.Tube(0.0, 0.16866, 0.0, 0.0), piston=D.Tube(0.0, 0.16866, 0.0, 0.0))
    q, qd, _, tau = _states(rng, 50, span=0.2)
    full = pw.forward_dynamics(optimized, q, qd, tau, bodies=light)
    simp = pw.forward_dynamics_simplified(optimized, q, qd, tau, bodies=light)
    np.testing.assert_allclose(simp, full, rtol=1e-10, atol=1e-10 * np.abs(full).max())


def test_simplified_model_deviation_is_measured(optimized, rng):
    # With the paper's tubes the legs are not negligible: the one-body legs miss the pistons'
    # motion along the leg (about a quarter of the platform's inertia here) and the legs' weight.
    q, qd, _, tau = _states(rng, 100, span=0.2)
    full = pw.forward_dynamics(optimized, q, qd, tau)
    simp = pw.forward_dynamics_simplified(optimized, q, qd, tau)
    rel = np.linalg.norm(simp - full, axis=-1) / np.linalg.norm(full, axis=-1)
    assert 0.1 < np.median(rel) < 0.5


# ---------------------------------------------------------------- MuJoCo (independent reference)
def test_mjcf_agrees_with_mujoco(optimized, rng):
    mujoco = pytest.importorskip("mujoco")
    from parawrist.dynamics.mjcf import mujoco_state

    for design in (optimized, optimized.replace(gravity=(0, 0, 9.81), delta=0.3)):
        m = mujoco.MjModel.from_xml_string(pw.to_mjcf(design))
        data = mujoco.MjData(m)
        assert (m.nq, m.nv, m.nu, m.neq) == (19, 15, 3, 3)
        worst = 0.0
        for _ in range(100):
            q, qd, _, tau = (x[0] for x in _states(rng, 1))
            data.qpos[:], data.qvel[:] = mujoco_state(design, q, qd)
            data.ctrl[:] = np.clip(tau, -design.max_force, design.max_force)
            mujoco.mj_forward(m, data)
            wd_mj = pw.rotation(q) @ data.qacc[:3]
            qdd = pw.forward_dynamics(design, q, qd, data.ctrl)
            wd = pw.euler_rate_matrix(q) @ qdd + pw.euler_rate_matrix_dot(q, qd) @ qd
            worst = max(worst, np.linalg.norm(wd_mj - wd) / np.linalg.norm(wd))
        assert worst < 1e-3
        # same masses in the compiled model
        assert sum(m.body_mass) == pytest.approx(
            pw.mass_model(design).platform_mass + 3 * (pw.mass_model(design).cylinder.mass
                                                      + pw.mass_model(design).piston.mass))
