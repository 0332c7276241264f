"""The sentry scenario: reference, metrics on a hand-made trajectory, determinism, options, the targets."""

import dataclasses
import json
import math
import pickle

import numpy as np
import pytest

import parawrist as pw
from parawrist.sentry.path import tab2_path
from parawrist.sentry.reference import (
    AimReference,
    kalman_track,
    noisy_fixes,
    roll_schedule,
    shape_reference,
)
from parawrist.sentry.scenario import (
    FOV_HALF_ANGLE,
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    scenario_metrics,
    sentry_design,
)


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def test_path_matches_the_conventions():
    p = tab2_path()
    assert p.length == pytest.approx(77.52, abs=0.01)
    assert p.duration == pytest.approx(55.4, abs=0.05)
    np.testing.assert_allclose(p.position(0.0), [30.8, 20.8])
    np.testing.assert_allclose(p.position(p.duration), [2.0, -3.0])
    np.testing.assert_allclose(np.linalg.norm(p.velocity(np.array([1.0, 30.0])), axis=1), 1.4)
    with pytest.raises(ValueError, match="speed"):
        tab2_path(-1.0)


def _hand_run(design, offset):
    # The reference is the exact aim; the "measured" pitch is off by a known constant.
    p = tab2_path()
    dt = 1e-3
    t = np.arange(0, 10.0, dt)
    xy = p.position(t)
    q_ref = pw.aim_angles(xy[:, 0], xy[:, 1], roll=0.3)
    q = q_ref + [0.0, offset, 0.0]
    los = pw.line_of_sight(xy[:, 0], xy[:, 1])
    perr = pw.pointing_error(q, los)
    ref = AimReference(t, q_ref, np.zeros_like(q), np.zeros_like(q), xy, xy)
    legs = pw.ik(design, q)
    z = np.zeros_like(q)
    return ScenarioRun(controller="hand", t=t, q=q, qd=z, command=z + 10.0, tau=z + 10.0, legs=legs, leg_speed=z,
                       saturated=np.zeros(t.size, bool), reference=ref, pointing_error=perr, metrics=None, status="ok")


def test_metrics_of_a_hand_made_trajectory(design):
    off = math.radians(0.05)
    run = _hand_run(design, off)
    np.testing.assert_allclose(run.pointing_error, off, atol=1e-12)  # a pitch offset turns the barrel by itself
    m = scenario_metrics(design, run)
    assert m["acquisition_time_s"] == 0.0
    assert m["rms_pointing_error_deg"] == pytest.approx(0.05, rel=1e-9)
    assert m["max_pointing_error_deg"] == pytest.approx(0.05, rel=1e-9)
    assert m["fov_fraction"] == 1.0 and m["peak_leg_force_N"] == 10.0
    np.testing.assert_allclose(m["rms_euler_error_deg"], [0.0, 0.05, 0.0], atol=1e-12)
    # outside the field of view: never acquired
    far = scenario_metrics(design, _hand_run(design, 2 * FOV_HALF_ANGLE))
    assert far["acquisition_time_s"] is None and far["fov_fraction"] == 0.0 and far["rms_pointing_error_deg"] is None


METRIC_KEYS = [
    "acquisition_time_s", "reacquisition_time_s", "rms_pointing_error_deg", "rms_pointing_error_mrad",
    "max_pointing_error_deg",
    "rms_error_at_turns_mrad", "max_error_at_turns_deg", "fov_fraction", "fov_fraction_after_acquisition",
    "out_of_reach_s", "out_of_reach_error_gap_deg", "lost_lock_s", "longest_lost_lock_s",
    "peak_leg_force_N", "peak_command_N", "peak_leg_speed_m_s", "saturated_fraction", "chatter_fraction",
    "chatter_fraction_run",
    "force_limit_respected",
    "speed_limit_respected", "stroke_respected", "worst_condition_number", "worst_condition_number_after_acquisition",
    "rms_euler_error_deg", "rms_leg_error_mm", "duration_s", "status", "out_of_reach_fraction", "rejected_fixes",
]


def test_metrics_are_a_frozen_read_only_mapping(design):
    m = scenario_metrics(design, _hand_run(design, math.radians(0.05)))
    d = m.to_dict()
    assert list(d) == METRIC_KEYS and list(m) == METRIC_KEYS and list(m.keys()) == METRIC_KEYS  # the JSON keys
    assert type(d) is dict and isinstance(d["rms_euler_error_deg"], list)
    assert m["peak_command_N"] == m.peak_command_N == m.get("peak_command_N") == 10.0
    assert "status" in m and "nope" not in m and m.get("nope", 1) == 1 and dict(m.items()) == d
    assert json.loads(json.dumps(m)) == json.loads(json.dumps(d))  # JSON writers take it as a dict
    for mutate in (lambda: m.__setitem__("status", "x"), lambda: m.pop("status"), lambda: m.update(a=1),
                   lambda: m.clear(), lambda: m.setdefault("a", 1)):
        with pytest.raises(TypeError, match="read-only"):
            mutate()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.status = "x"
    assert dict(m) == d and m == d
    assert pickle.loads(pickle.dumps(m)) == m


def test_kalman_filter_tracks_a_straight_walk():
    p = tab2_path()
    ft, fxy = noisy_fixes(p, rate=25.0, sigma=0.2, seed=3)
    t = np.linspace(2.0, 8.0, 50)  # first segment
    kt = kalman_track(ft, fxy, t, sigma=0.2, accel_psd=0.1)
    err = np.linalg.norm(kt.position - p.position(t), axis=1)
    # a raw fix is off by 0.2 * sqrt(pi / 2) = 0.25 m on average; the filter more than halves it
    assert err.mean() < 0.15
    np.testing.assert_allclose(np.linalg.norm(kt.velocity, axis=1).mean(), 1.4, rtol=0.1)
    lead = kalman_track(ft, fxy, t, sigma=0.2, accel_psd=0.1, lead=1.0)
    np.testing.assert_allclose(lead.position - kt.position, kt.velocity * 1.0, atol=1e-9)


def test_noisy_fixes_are_seeded():
    p = tab2_path()
    a = noisy_fixes(p, seed=1)[1]
    np.testing.assert_array_equal(a, noisy_fixes(p, seed=1)[1])
    assert not np.array_equal(a, noisy_fixes(p, seed=2)[1])


def test_roll_schedule_keeps_away_from_the_singularity(design):
    T = pw.sentry.TAB2_POINTS
    q = pw.aim_angles(np.linspace(T[2, 0], T[4, 0], 400), np.linspace(T[2, 1], T[4, 1], 400), roll=0.01)
    roll = roll_schedule(design, q[:, 1], q[:, 2], decimate=10)
    qs = q.copy()
    qs[:, 0] = roll
    ic_paper = pw.inverse_condition(design, q)
    ic_sched = pw.inverse_condition(design, qs)
    assert np.median(ic_sched) > np.median(ic_paper)
    assert pw.feasible(design, qs).ok.all()
    # det J changes sign along the segment whatever the roll: the crossing is topological
    assert np.sign(pw.jacobian_det(design, qs[0])) != np.sign(pw.jacobian_det(design, qs[-1]))


def test_shaping_limits_rate_and_acceleration():
    n, dt = 2000, 1e-3
    tgt = np.tile([0.0, 0.0, 0.6], (n, 1))
    q, qd, qdd = shape_reference(tgt, dt, rate_max=2.0, accel_max=30.0, q0=np.zeros(3))
    assert np.abs(qd).max() <= 2.0 + 1e-12 and np.abs(qdd).max() <= 30.0 + 1e-9
    assert abs(q[-1, 2] - 0.6) < 1e-6


def test_same_seed_same_result(design):
    sc = Scenario(noise=0.2, seed=7)
    a = run_scenario("pid", sc, design=design)
    b = run_scenario("pid", sc, design=design)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.metrics == b.metrics


def test_bad_scenario_options():
    with pytest.raises(ValueError, match="speed"):
        Scenario(speed=0.0)
    with pytest.raises(ValueError, match="noise"):
        Scenario(noise=-1.0)
    with pytest.raises(ValueError, match="mass_error"):
        Scenario(mass_error=-1.0)
    with pytest.raises(ValueError, match="whole multiple"):
        Scenario(control_dt=1e-3, physics_dt=7e-4)
    with pytest.raises(ValueError, match="controller"):
        run_scenario("lqr")


def test_walking_targets(design):
    # The targets: best RMS after acquisition <= 0.1 deg, first aim acquired in < 1 s, limits kept.
    ref = build_reference(design, Scenario())
    runs = {c: run_scenario(c, Scenario(), design=design, reference=ref) for c in ("pid", "computed_torque")}
    for r in runs.values():
        m = r.metrics
        assert r.status == "ok"
        assert m["acquisition_time_s"] < 1.0
        assert m["rms_pointing_error_deg"] < 0.1
        assert m["force_limit_respected"] and m["speed_limit_respected"]


def test_bandwidth_search_picks_the_best_admissible():
    from parawrist.sentry.tuning import tune_bandwidth

    scan = tune_bandwidth("pid", omegas=(10.0, 40.0))
    # 10 rad/s is too slow to acquire within 1 s; 40 rad/s is admissible and chosen
    assert not np.isfinite(scan.rms_mrad[0]) and np.isfinite(scan.rms_mrad[1]) and scan.best == 40.0
    with pytest.raises(ValueError, match="omegas"):
        tune_bandwidth("pid", omegas=(-1.0,))


def test_chatter_fraction_on_synthetic_commands():
    from parawrist.sentry.scenario import chatter_fraction

    n = 1000
    smooth = np.column_stack([np.linspace(0.0, 50.0, n), np.sin(np.linspace(0, 6, n)) * 80.0, np.zeros(n)])
    assert chatter_fraction(smooth) == 0.0
    # a +-20 N alternation on leg 2 over the second half: every step there reverses its change by 40 N
    alt = smooth.copy()
    alt[n // 2:, 1] += 20.0 * (-1.0) ** np.arange(n - n // 2)
    frac = chatter_fraction(alt)
    assert frac == pytest.approx((n - n // 2 - 1) / (n - 2), abs=2.0 / n)
    assert chatter_fraction(alt, start=n // 2 + 1) == pytest.approx(1.0)
    # below the 5 N threshold it is not chatter (a 2 N alternation reverses by 4 N)
    small = smooth.copy()
    small[:, 0] += 2.0 * (-1.0) ** np.arange(n)
    assert chatter_fraction(small) == 0.0
    assert chatter_fraction(small, threshold=3.0) > 0.99
    assert chatter_fraction(np.zeros((2, 3))) == 0.0
