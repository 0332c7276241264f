"""The safety layer of the compiled loop (issue 10, part 3): the stroke guard in every controller's step.

Whatever the reference (steps and sinusoids far beyond the stroke, a reference on the stroke's end, a
slew at the speed limit into an end), no controller family drives a leg out of its stroke or beyond
the actuator limits, on the sentry design and on an upright ``paper-initial``; the same references
without the guard do cross (so these tests can fail).  The model the guard brakes with (the
leg-space dynamics) against the plant; the guard leaves a good run alone; it counts as saturation.
"""

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import loop as kl
from parawrist._core import sim as ks
from parawrist._core.dynamics import accelerations_batch
from parawrist.control import CONTROLLERS, closed_loop, tuned
from parawrist.control.controllers import guard_record
from parawrist.dynamics.model import plant_record
from parawrist.kinematics.jacobian import jacobian_euler
from parawrist.sentry.scenario import DEFAULT_BANDWIDTH, Scenario, build_reference, run_scenario, sentry_design
from parawrist.sentry.track import Track
from parawrist.sim.result import from_trace
from parawrist.tolerances import GUARD_MARGIN, LIMIT_TOL

DT = 1e-3
N = 3000
Q0 = np.array([0.01, 0.0, 0.0])  # the sentry's start: the singular home pose
DESIGNS = {
    "sentry": sentry_design,  # paper-optimized hanging inverted
    "paper_initial_upright": lambda: pw.Design.preset("paper-initial", gravity=(0.0, 0.0, -9.81)),
}


def _leg_end_roll(design):
    """The roll (rad, pitch = yaw = 0) at which leg 3 reaches the stroke's lower end (bisection)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pw.ik(design, [mid, 0.0, 0.0])[2] > design.stroke[0] else (lo, mid)
    return hi


def bad_references(design):
    """``name -> (q, qd, qdd)`` (N, 3) of references that leave the stroke."""
    t = np.arange(N) * DT
    out = {}
    q = np.tile(Q0, (N, 1))  # steps of +-0.9 rad in pitch: a leg 2-5 cm past its end
    q[200:, 1] = 0.9
    q[1500:, 1] = -0.9
    out["step"] = (q, np.zeros_like(q), np.zeros_like(q))
    A, w = np.array([0.5, 0.7, 1.2]), 2 * np.pi * np.array([1.3, 1.0, 0.7])  # sinusoids beyond the stroke
    out["sinusoid"] = (Q0 + A * np.sin(w * t[:, None]), A * w * np.cos(w * t[:, None]),
                       -A * w**2 * np.sin(w * t[:, None]))
    r_end = _leg_end_roll(design)  # a ramp onto the stroke's end, held there
    q = np.zeros((N, 3))
    q[:, 0] = np.minimum(t / 0.5, 1.0) * r_end
    qd = np.zeros_like(q)
    qd[t < 0.5, 0] = r_end / 0.5
    out["at_the_end"] = (q, qd, np.zeros_like(q))
    Jq = pw.jacobian_euler(design, Q0)  # a pitch slew at the speed limit of the fastest leg, into an end
    rate = design.max_speed / np.abs(Jq[:, 1]).max()
    q = np.tile(Q0, (N, 1))
    q[:, 1] = rate * t
    qd = np.zeros_like(q)
    qd[:, 1] = rate
    out["slew_at_vmax"] = (q, qd, np.zeros_like(q))
    return out


def unguarded(design, controller, ref):
    """The closed loop with the stroke guard switched off (the behaviour before issue 10), from Q0 at rest."""
    law = controller.pack(design)._replace(guard=guard_record(design, on=False))
    trace = ks.new_trace(ref[0].shape[0])
    status, m = kl.run_loop(law, plant_record(design), *(np.ascontiguousarray(x) for x in ref), Q0.copy(),
                            np.zeros(3), DT, 1, trace)
    return from_trace(trace, DT, status, m, "unguarded", design.stroke)


def leg_speeds(design, r):
    return np.einsum("nij,nj->ni", pw.jacobian_euler(design, r.q), r.qd)


@pytest.fixture(scope="module", params=list(DESIGNS))
def case(request):
    design = DESIGNS[request.param]()
    return request.param, design, bad_references(design)


def test_references_leave_the_stroke(case):
    _, design, refs = case
    lo, hi = design.stroke
    for name, (q, _, _) in refs.items():
        legs = pw.ik(design, q)
        if name == "at_the_end":
            assert abs(legs.min() - lo) < 1e-12  # exactly on the end
        else:
            assert legs.min() < lo - 0.01 or legs.max() > hi + 0.01, name  # centimetres beyond it


@pytest.mark.parametrize("family", CONTROLLERS)
def test_no_controller_crosses_a_stroke_end(case, family):
    dname, design, refs = case
    ctrl = tuned(family, design, DEFAULT_BANDWIDTH[family])
    lo, hi = design.stroke
    crossed = []
    for name, ref in refs.items():
        r = closed_loop(design, ctrl, *ref, q0=Q0)
        assert r.success, (dname, family, name, r.message)
        assert r.n_periods == N
        assert r.legs.min() >= lo and r.legs.max() <= hi, (name, r.legs.min(), r.legs.max())
        assert np.abs(r.command).max() <= design.max_force and np.abs(r.tau).max() <= design.max_force + LIMIT_TOL
        assert np.abs(leg_speeds(design, r)).max() <= design.max_speed, name
        if name == "at_the_end":  # kept off the end by the guard's margin, give or take 50 um
            assert r.legs.min() >= lo + GUARD_MARGIN - 5e-5
        u = unguarded(design, ctrl, ref)
        if not u.success:
            assert "left its stroke" in u.message
            crossed.append(name)
    # without the guard the same references drive a leg out (the first slew of some is survived)
    assert {"sinusoid", "at_the_end", "slew_at_vmax"} <= set(crossed), (dname, family, crossed)


def test_without_the_guard_every_reference_crosses_for_some_controller(case):
    _, design, refs = case
    for name, ref in refs.items():
        assert any(not unguarded(design, tuned(c, design, DEFAULT_BANDWIDTH[c]), ref).success
                   for c in CONTROLLERS), name


def test_leg_space_dynamics_against_the_plant():
    """The guard's model: d_ddot = Lambda tau + b, against the leg accelerations of the plant's forward
    dynamics (seeded random states)."""
    design = sentry_design()
    plant = plant_record(design, limits=False)
    rng = np.random.default_rng(3)
    cw = kl.new_ctrl_work()
    for _ in range(10):
        q, qd, tau = rng.uniform(-0.4, 0.4, 3), rng.uniform(-2.0, 2.0, 3), rng.uniform(-60.0, 60.0, 3)
        kl.leg_space_dynamics(plant.geo, plant.bodies, q, qd, cw)
        pred = cw.mat[kl.C_LAM] @ tau + cw.vec[kl.C_GB]
        qdd = np.empty((1, 3))
        accelerations_batch(plant, q[None], qd[None], tau[None], qdd)
        h = 1e-6

        def speed(sign, q=q, qd=qd, a=qdd[0], h=h):
            return pw.jacobian_euler(design, q + sign * h * qd + 0.5 * h * h * a) @ (qd + sign * h * a)

        np.testing.assert_allclose(pred, (speed(1) - speed(-1)) / (2 * h), rtol=1e-6, atol=1e-6)
        L = cw.mat[kl.C_LAM]
        np.testing.assert_allclose(L, L.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(L) > -1e-12)  # J M^-1 J^T: symmetric, positive semi-definite


def test_the_guard_leaves_a_good_run_alone():
    """On the sentry's reference (inside the safe set) the guarded and unguarded loops are bit-identical."""
    design = sentry_design()
    ref = build_reference(design, Scenario())
    ref3 = tuple(np.ascontiguousarray(x[:N]) for x in (ref.q, ref.qd, ref.qdd))
    for c in CONTROLLERS:
        ctrl = tuned(c, design, DEFAULT_BANDWIDTH[c])
        g, u = closed_loop(design, ctrl, *ref3, q0=Q0), unguarded(design, ctrl, ref3)
        assert g.success and u.success
        np.testing.assert_array_equal(g.command, u.command)
        np.testing.assert_array_equal(g.q, u.q)


def test_a_guarded_command_counts_as_saturated_and_the_integrator_may_only_shrink():
    """A leg 0.2 mm from its end moving into it at 0.1 m/s: the guard cuts the command (within fmax) so
    the leg decelerates (the model's prediction) and flags it; the next step holds the integral where it
    would grow and lets it shrink (a wound-up integral pushing into the end must be able to let go)."""
    design = sentry_design()
    r_end = _leg_end_roll(design)
    q = np.array([r_end - 0.0008, 0.0, 0.0])  # leg 3 just above the lower end
    d = pw.ik(design, q)
    assert 0.0 < d[2] - design.stroke[0] < 1e-3
    Jq = pw.jacobian_euler(design, q)
    qd = np.linalg.lstsq(Jq, [0.0, 0.0, -0.1], rcond=None)[0]  # leg 3 at 0.1 m/s towards the end
    ctrl = tuned("pid", design, 100.0)
    ref = (q + [0.3, 0.0, 0.0], np.zeros(3), np.zeros(3))  # the reference drives it further
    law = ctrl.pack(design)
    plant = plant_record(design)
    st, tau = np.zeros(kl.STATE_SIZE), np.empty(3)
    kl.controller_step_alone(law._replace(guard=guard_record(design, on=False)), plant, st, q, qd, *ref, DT, tau)
    free = tau.copy()
    st = np.zeros(kl.STATE_SIZE)
    kl.controller_step_alone(law, plant, st, q, qd, *ref, DT, tau)
    assert not np.array_equal(tau, free) and st[kl.SATURATED] == 2.0  # limited by the stroke guard
    assert np.abs(tau).max() <= design.max_force
    cw = kl.new_ctrl_work()
    kl.leg_space_dynamics(plant.geo, law.model, q, qd, cw)
    acc = cw.mat[kl.C_LAM] @ tau + cw.vec[kl.C_GB]
    acc_free = cw.mat[kl.C_LAM] @ free + cw.vec[kl.C_GB]
    assert acc[2] > acc_free[2] + 1.0  # it brakes harder than the controller asked (m/s^2)
    st[:3] = [-5e-4, 2e-4, 3e-4]  # the roll error (0.3 rad) would add 3e-4 rad s to the first
    kl.controller_step_alone(law, plant, st, q, qd, *ref, DT, tau)
    np.testing.assert_allclose(st[:3], [-2e-4, 2e-4, 3e-4], rtol=1e-9)  # it may only shrink
    st[:3] = [1e-4, 2e-4, 3e-4]
    kl.controller_step_alone(law, plant, st, q, qd, *ref, DT, tau)
    np.testing.assert_array_equal(st[:3], [1e-4, 2e-4, 3e-4])  # growing: held


def test_a_wide_yaw_track_no_longer_aborts():
    """A feasible track beside the mount (yaw -80 to -100 deg): computed torque's first slew overshot into
    a stroke end and aborted the run (issue 10); with the guard every controller acquires within a
    second, inside the limits, without chatter."""
    design = sentry_design()
    sc = Scenario(track=Track.from_waypoints([[2, 12], [-2, 12], [2, 14]], 1.4))
    ref = build_reference(design, sc)
    assert pw.feasible(design, ref.q).ok.all()
    ct = tuned("computed_torque", design, DEFAULT_BANDWIDTH["computed_torque"])
    u = unguarded(design, ct, (ref.q, ref.qd, ref.qdd))
    assert not u.success and "left its stroke" in u.message
    for c in CONTROLLERS:
        m = run_scenario(c, sc, design=design, reference=ref).metrics
        assert m["status"] == "ok" and m["acquisition_time_s"] < 1.0, (c, m["acquisition_time_s"])
        assert m["force_limit_respected"] and m["speed_limit_respected"]
        assert m["chatter_fraction"] < 0.01 and m["chatter_fraction_run"] < 0.01


# ---------------------------------------------------------------------------- the force lag (issue 10)
def test_with_a_force_lag_the_speed_guard_brakes_a_lag_earlier():
    """The guard watches ``d_dot + d_ddot T``: a leg at 0.6 of the speed limit gaining 40 m/s^2 is, one 2 ms
    lag on, at 0.76 of it, so the lag-aware law scales the command down where the ideal one does not."""
    design = sentry_design()
    plant = plant_record(design)
    law = tuned("pid", design, 100.0).pack(design)
    lagged = kl.with_lag(law, 2e-3)
    assert lagged.guard[kl.G_LAG] == 2e-3 and law.guard[kl.G_LAG] == 0.0  # a copy: the law is untouched
    q = np.array([0.05, -0.1, -0.3])
    jq = jacobian_euler(design, q)
    vmax, dt = design.max_speed, 1e-3
    dd = np.array([0.6 * vmax, 0.0, 0.0])
    qd = np.linalg.solve(jq, dd)
    qr, qdr, qddr = q + 1e-4, qd, np.zeros(3)  # a reference a little ahead: the PID pushes, unsaturated
    out = {}
    for name, lw in (("ideal", law), ("lagged", lagged)):
        st = np.zeros(kl.STATE_SIZE)
        st[kl.PREV_DD:kl.PREV_DD + 3] = dd - np.array([40.0, 0.0, 0.0]) * dt  # gaining 40 m/s^2
        tau = np.empty(3)
        kl.controller_step_alone(lw, plant, st, q, qd, qr, qdr, qddr, dt, tau)
        out[name] = (tau.copy(), st[kl.SATURATED])
    assert out["ideal"][1] == 0.0 and out["lagged"][1] > 0.5  # only the lag-aware guard acts
    assert out["lagged"][0][0] < min(out["ideal"][0][0], 0.0) - 10.0  # and leg 1 brakes against its motion


def test_with_friction_no_controller_exceeds_the_speed_limit():
    """The robustness battery's zigzag sprint (7 m/s) with every realism option: computed torque reached
    0.50-0.555 m/s before the guards knew of the 2 ms force lag (docs/realism.md), now stays below 0.5."""
    from parawrist.sentry.robustness import battery

    sc = Scenario(track=battery(n_random=0)["zigzag_sprint"], realism="encoders+friction+latency")
    design = sentry_design()
    ref = build_reference(design, sc)
    for c in ("computed_torque", "fuzzy_pd"):
        m = run_scenario(c, sc, design=design, reference=ref).metrics
        assert m["status"] == "ok" and m["speed_limit_respected"] and m["stroke_respected"], c
        assert 0.35 < m["peak_leg_speed_m_s"] <= design.max_speed + LIMIT_TOL, (c, m["peak_leg_speed_m_s"])
