"""The reachability-aware aim reference (``CONVENTIONS.md``, "Reachability and the safe set"): tracks that
leave the wrist's reach, the safe set at every sample, the nearest feasible aim out of reach, the
reachability metrics and the trajectory column."""

import math

import numpy as np
import pytest

import parawrist as pw
from parawrist._core.reach import BOUNDARY_INSET
from parawrist.control.controllers import CONTROLLERS
from parawrist.report.csv import TRAJECTORY_COLUMNS, TRAJECTORY_UNITS, trajectory_table
from parawrist.sentry.reference import AimReference, _boundary_rate, aim_reference, shape_reference
from parawrist.sentry.scenario import (
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    scenario_metrics,
    sentry_design,
)
from parawrist.sentry.track import Track
from parawrist.workspace import nearest_feasible, reachable
from parawrist.workspace.reach import reach_track

MARGIN = 0.002
DT = 1e-3

#: Tracks that leave the reach of the sentry (mount at 3 m, aim 1.5 m above the ground).  The reach
#: of ``sentry_design()`` (tests/test_reach.py probes it the same way) ends near yaw +-118 deg at the
#: horizon and near pitch -30 deg (2.6 m from the foot of the mount) in front.
TRACKS = {
    # from in front to the side and behind the mount, back to the side, then in front again
    "side_and_back": Track.from_waypoints([[12, 0], [4, -8], [-6, -8], [4, -8], [12, 4]], 1.4, name="side"),
    # towards the mount, within 1.5 m of its foot (steeper than the reach), and away
    "close_pass": Track.from_waypoints([[10, -2], [1.5, 0], [10, 2]], 1.4, name="close"),
    # past the mount's side, behind it and back on the other side: the aim slews across the front once
    "behind_and_round": Track.from_waypoints([[10, 3], [-8, 3], [-8, -3], [10, -3]], 1.4, name="behind"),
}
#: Jumps of the nearest boundary point on each track (a slew from one side of the reach to the other).
JUMPS = {"side_and_back": 0, "close_pass": 0, "behind_and_round": 1}


@pytest.fixture(scope="module")
def design():
    return sentry_design()


@pytest.fixture(scope="module")
def safe(design):
    return design.replace(stroke=(design.stroke[0] + MARGIN, design.stroke[1] - MARGIN))


@pytest.fixture(scope="module")
def refs(design):
    return {name: build_reference(design, Scenario(track=tr)) for name, tr in TRACKS.items()}


@pytest.fixture(scope="module")
def runs(design, refs):
    return {name: {c: run_scenario(c, Scenario(track=TRACKS[name]), design=design, reference=refs[name])
                   for c in CONTROLLERS} for name in TRACKS}


def _los(ref):
    return pw.line_of_sight(ref.target_xy[:, 0], ref.target_xy[:, 1])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _brute_reachable(safe_design, u, step_deg=0.25):
    """Some roll on a ``step_deg`` grid is feasible for the barrel along each unit vector (tests/test_reach.py)."""
    roll = np.radians(np.arange(-180.0, 180.0, step_deg))
    pitch = np.arctan2(-u[:, 2], np.hypot(u[:, 0], u[:, 1]))
    yaw = np.arctan2(u[:, 1], u[:, 0])
    q = np.stack(np.broadcast_arrays(roll[None, :], pitch[:, None], yaw[:, None]), axis=-1)
    return pw.feasible(safe_design, q).ok.any(axis=1)


# ---------------------------------------------------------------------------- the reference
@pytest.mark.parametrize("name", list(TRACKS))
def test_the_reference_stays_in_the_safe_set(refs, safe, name):
    ref = refs[name]
    out = ~ref.reachable
    assert 0.5 < out.sum() * DT < 0.7 * ref.t[-1]  # the track does leave the reach, for a while
    assert pw.feasible(safe, ref.q).ok.all()  # every shaped sample, 2 mm of stroke at both ends
    assert pw.feasible(safe, ref.aim_q).ok.all()  # and every target the shaping follows
    e_aim = pw.pointing_error(ref.aim_q, _los(ref))
    assert np.all(e_aim[ref.reachable] < 1e-12)  # reachable: exactly at the target
    np.testing.assert_allclose(e_aim, ref.reach_error, atol=1e-12)  # else: at the nearest-feasible distance
    assert np.all(ref.reach_error[ref.reachable] == 0.0) and np.all(ref.reach_error[out] > 0.0)
    # continuous: steps of the aim below 1 deg but at the jumps of the nearest point
    assert ref.aim_jump.sum() == JUMPS[name]
    steps = np.abs(np.diff(ref.aim_q, axis=0)).max(axis=1)
    assert steps[~ref.aim_jump[1:]].max() < math.radians(1.0)
    # the shaped reference never jumps: within the rate limit (3 rad/s) at every step, the slew included
    assert np.abs(np.diff(ref.q, axis=0)).max() <= 3.0 * DT * (1.0 + 1e-9)
    assert np.abs(ref.qd).max() <= 3.0


def test_reachability_against_brute_force_over_roll(refs, design, safe):
    for ref in refs.values():
        u = _unit(_los(ref))[::25]
        ok = ref.reachable[::25]
        brute = _brute_reachable(safe, u)
        assert np.array_equal(ok | brute, ok)  # whatever the brute force reaches, the reference does
        assert np.array_equal(ok, reachable(design, u).ok)  # and it is the library's reachability test
        # the nearest-feasible distance of the warm-started search against the cold one, where the cold
        # one is upright (not on the flipped branch: test_the_flipped_branch_is_outside_...)
        cold = nearest_feasible(design, u[~ok])
        up = np.abs(np.angle(np.exp(1j * cold.q[:, 0]))) < math.pi / 2
        warm = ref.reach_error[::25][~ok]
        # (the warm point is taken BOUNDARY_INSET into the reach, where its arc of rolls has a width)
        assert np.all(warm[up] <= cold.error[up] + BOUNDARY_INSET + math.radians(1e-3)), \
            np.degrees(warm - cold.error)[up].max()
        assert np.all(warm >= cold.error - math.radians(0.1))  # the cold search is within 0.1 deg of the minimum


def test_reach_track_against_the_batch_functions(design):
    # a sequence of lines of sight sweeping out of the reach at the horizon and back
    yaw = np.radians(np.concatenate([np.linspace(60.0, 140.0, 800), np.linspace(140.0, 60.0, 800)]))
    pitch = np.radians(-5.0 + 2.0 * np.sin(np.linspace(0.0, 6.0, yaw.size)))
    los = np.stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=-1) * 7.0
    tr = reach_track(design, los)
    np.testing.assert_array_equal(tr.ok, reachable(design, los).ok)
    assert 200 < (~tr.ok).sum() < 1400
    cold = nearest_feasible(design, los[~tr.ok][::20])
    warm = tr.error[~tr.ok][::20]
    # no worse than the cold search, but where the cold one is on the flipped branch (roll near pi,
    # looking up): feasible, but not connected to home (the 2 deg workspace map), so no motion reaches
    # it and the aim stays upright
    upright = np.abs(np.angle(np.exp(1j * cold.q[:, 0]))) < math.pi / 2
    assert upright.sum() > 0.5 * upright.size
    # (between its refinements, every 50 samples, the warm point lags a minimum that moves round a corner
    # of the reach, here the pose with every leg at full length: 0.013 deg at most on this sweep)
    assert np.all(warm[upright] <= cold.error[upright] + math.radians(0.02)), np.degrees(warm - cold.error)[upright].max()
    assert np.all(warm >= cold.error - math.radians(0.1))
    assert pw.feasible(design.replace(stroke=(0.172, 0.328)), tr.q).ok.all()
    np.testing.assert_allclose(pw.pointing_error(tr.q, los), tr.error, atol=1e-12)
    assert not tr.ok.flags.writeable and tr.margin == MARGIN
    for kw, word in (({"los": np.zeros((3, 3))}, "los"), ({"los": np.ones(3)}, "los"), ({"refine_every": 0}, "refine_every"),
                     ({"global_every": 1.5}, "global_every"), ({"roll": [0.0, 1.0]}, "roll"),
                     ({"angles": np.zeros((2, 2))}, "angles"), ({"margin": -1.0}, "margin")):
        args = {"los": los[:5], **kw}
        with pytest.raises(ValueError, match=rf"^{word}:"):
            reach_track(design, **args)


def test_the_shaping_keeps_the_safe_set(refs, design, safe):
    ref = refs["side_and_back"]
    kw = dict(rate_max=3.0, accel_max=60.0, q0=(0.01, 0.0, 0.0), design=design, leg_speed_max=0.25)
    q_free, _, _ = shape_reference(ref.aim_q, DT, **kw)
    rate = _boundary_rate(ref.aim_q, DT, ~ref.reachable, ref.aim_jump)  # smoothed along the boundary
    assert np.array_equal(rate[ref.reachable & (ref.reach_error == 0)][:100],
                          np.gradient(ref.aim_q, DT, axis=0)[ref.reachable][:100])  # far from it unchanged
    q_safe, qd, qdd = shape_reference(ref.aim_q, DT, safe=True, target_rate=rate, **kw)
    q_raw, _, qdd_raw = shape_reference(ref.aim_q, DT, safe=True, **kw)
    out = ~ref.reachable
    # the search's refinement steps made acceleration steps of 10-30 rad/s^2 along the boundary (829 of the
    # 8065 samples out of reach stepped by more than 10 rad/s^2; 147 with the smoothed rates); with the
    # boundary point inside the reach (BOUNDARY_INSET) its moving average stays in the safe set and is
    # itself smooth: 12 steps without the smoothed rates
    def steps(a):
        return int((np.abs(np.diff(a, axis=0)).max(axis=1)[out[1:]] > 10.0).sum())
    assert steps(qdd_raw) < 0.01 * out.sum() and steps(qdd) < 0.01 * out.sum()
    assert not pw.feasible(safe, q_free).ok.all()  # the tracker alone cuts the corners of the reach
    assert pw.feasible(safe, q_safe).ok.all()
    assert np.abs(q_safe - ref.q).max() < 1e-3  # the reference is that shaping (with the targets' own rates)
    assert np.abs(q_safe - q_free).max() < 0.01  # and barely moves it
    assert np.abs(qd).max() <= 3.0
    with pytest.raises(ValueError, match="^safe:"):
        shape_reference(ref.aim_q, DT, rate_max=3.0, accel_max=60.0, safe=True)


def test_an_unsafe_reference_can_still_be_built(design, safe):
    sc = Scenario(track=TRACKS["close_pass"])
    free = aim_reference(design, sc.target_track, DT, safe=False)
    assert not pw.feasible(safe, free.q).ok.all()  # the aim angles alone leave the reach
    assert (~free.reachable).sum() == (~build_reference(design, sc).reachable).sum()


# ---------------------------------------------------------------------------- the controllers
@pytest.mark.parametrize("name", list(TRACKS))
def test_every_controller_follows_the_boundary_and_reacquires(runs, refs, name):
    ref = refs[name]
    for c, run in runs[name].items():
        m = run.metrics
        assert run.status == "ok" and m["status"] == "ok", (c, run.status)
        # the periods held from a sample out of reach (the last sample ends the run: issue 17)
        assert m["out_of_reach_s"] == pytest.approx((~ref.reachable[:-1]).sum() * DT, abs=1e-12)
        assert m["out_of_reach_s"] <= m["duration_s"]
        assert m["stroke_respected"] is True, c
        if m["acquisition_time_s"] is None or m["acquisition_time_s"] > 1.0:
            continue  # the kinematic leg servo on the close pass (it acquires late; its own issue)
        assert m["out_of_reach_error_gap_deg"] < 0.1, (c, m["out_of_reach_error_gap_deg"])
        assert m["reacquisition_time_s"] < 1.0, (c, m["reacquisition_time_s"])
        # tracking metrics over the reachable time only: the error out of reach is metres of arc
        assert m["max_pointing_error_deg"] < np.degrees(ref.reach_error.max())
    good = [c for c, r in runs[name].items() if c != "kinematic"]
    assert all(runs[name][c].metrics["rms_pointing_error_deg"] < 0.1 for c in good)


def test_the_pointing_error_out_of_reach_is_the_distance_to_the_boundary(runs, refs):
    ref = refs["side_and_back"]
    run = runs["side_and_back"]["computed_torque"]
    out = ~ref.reachable
    gap = np.abs(run.pointing_error - ref.reach_error)[out]
    assert np.degrees(ref.reach_error.max()) > 10.0  # far out of reach (12.5 deg)
    assert np.degrees(gap.max()) < 0.1  # everywhere out of reach, the exit included, on this track


# ---------------------------------------------------------------------------- metrics and CSV
def _synthetic_run(design, reachable_mask, e, reach_error, legs=None, jump=None):
    n = e.size
    t = np.arange(n) * DT
    q = np.tile([0.0, -0.1, 0.0], (n, 1))
    z = np.zeros_like(q)
    xy = np.tile([10.0, 0.0], (n, 1))
    ref = AimReference(t, q, z, z, xy, xy, None, reachable_mask, reach_error, q, jump)
    legs = pw.ik(design, q) if legs is None else legs
    return ScenarioRun(controller="hand", t=t, q=q, qd=z, command=z, tau=z, legs=legs, leg_speed=z,
                       saturated=np.zeros(n, bool), reference=ref, pointing_error=e, metrics=None, status="ok")


def test_reachability_metrics_of_a_synthetic_run(design):
    n = 6000
    reach = np.ones(n, bool)
    reach[2000:3000] = False  # out of reach for 1 s
    rerr = np.where(reach, 0.0, 0.1)
    e = np.full(n, 1e-3)
    e[2000:3000] = 0.1 + 2e-3  # 2 mrad above the boundary distance
    e[2000:2400] = 0.1 + 0.05  # ... but more during the first 0.4 s after the exit (not counted)
    e[3000:3300] = 0.05  # out of view for 0.3 s after the return (fov 1.1 deg = 0.0192 rad)
    e[4000] = 0.5  # one bad sample in reach: counts in the tracking metrics
    m = scenario_metrics(design, _synthetic_run(design, reach, e, rerr))
    assert m["acquisition_time_s"] == 0.0
    assert m["out_of_reach_s"] == pytest.approx(1.0, abs=1e-12)
    assert m["reacquisition_time_s"] == pytest.approx(0.3, abs=1e-9)
    assert m["out_of_reach_error_gap_deg"] == pytest.approx(math.degrees(2e-3), rel=1e-9)
    assert m["max_pointing_error_deg"] == pytest.approx(math.degrees(0.5), rel=1e-12)
    ea = np.concatenate([e[500:2000], e[3000:]])  # after the 0.5 s hold, reachable samples only
    assert m["rms_pointing_error_mrad"] == pytest.approx(1e3 * np.sqrt(np.mean(ea**2)), rel=1e-12)
    assert m["fov_fraction_after_acquisition"] == pytest.approx(np.mean(ea < math.radians(1.1)), rel=1e-12)
    assert m["fov_fraction"] == pytest.approx(np.mean(e < math.radians(1.1)), rel=1e-12)  # every sample
    assert m["stroke_respected"] is True
    # never returns: no re-acquisition time; never leaves: none either, and no gap
    reach2 = reach.copy()
    reach2[2000:] = False
    m2 = scenario_metrics(design, _synthetic_run(design, reach2, e, np.where(reach2, 0.0, 0.1)))
    # out of reach from 2 s to the end of the run at 5.999 s (the last sample holds for no period: issue 17)
    assert m2["reacquisition_time_s"] is None and m2["out_of_reach_s"] == pytest.approx(3.999, abs=1e-12)
    assert m2["out_of_reach_s"] <= m2["duration_s"]
    m3 = scenario_metrics(design, _synthetic_run(design, np.ones(n, bool), np.full(n, 1e-3), np.zeros(n)))
    assert m3["reacquisition_time_s"] is None and m3["out_of_reach_error_gap_deg"] is None and m3["out_of_reach_s"] == 0.0
    # a return the run ends before re-acquiring counts with the time to the end
    e4 = e.copy()
    e4[3000:] = 0.05
    assert scenario_metrics(design, _synthetic_run(design, reach, e4, rerr))["reacquisition_time_s"] == \
        pytest.approx((n - 1 - 3000) * DT, abs=1e-9)
    # a jump of the boundary point: excluded until the reference arrives (here at once) and 0.5 s more
    jump = np.zeros(n, bool)
    jump[2600] = True
    e5 = e.copy()
    e5[2600:3000] = 0.3
    m5 = scenario_metrics(design, _synthetic_run(design, reach, e5, rerr, jump=jump))
    assert m5["out_of_reach_error_gap_deg"] == pytest.approx(math.degrees(2e-3), rel=1e-9)
    assert scenario_metrics(design, _synthetic_run(design, reach, e5, rerr))["out_of_reach_error_gap_deg"] == \
        pytest.approx(math.degrees(0.2), rel=1e-9)
    # a leg past its stroke end
    legs = pw.ik(design, np.tile([0.0, -0.1, 0.0], (n, 1)))
    legs[100, 1] = design.stroke[1] + 1e-6
    assert scenario_metrics(design, _synthetic_run(design, reach, e, rerr, legs=legs))["stroke_respected"] is False


def test_the_trajectory_table_gains_target_reachable(runs, refs):
    run = runs["side_and_back"]["pid"]
    table = trajectory_table(run)
    i = TRAJECTORY_COLUMNS.index("target_reachable")
    assert TRAJECTORY_COLUMNS[i - 1] == "pointing_error" and TRAJECTORY_UNITS["target_reachable"] == "1/0"
    assert table.shape == (run.t.size, len(TRAJECTORY_COLUMNS))
    np.testing.assert_array_equal(table[:, i], refs["side_and_back"].reachable.astype(float))
    assert set(np.unique(table[:, i])) == {0.0, 1.0}


def test_a_reference_without_reachability_is_all_reachable():
    t = np.arange(5) * DT
    q = np.zeros((5, 3))
    ref = AimReference(t, q, q, q, np.zeros((5, 2)), np.zeros((5, 2)))
    assert ref.reachable.all() and not ref.reach_error.any() and ref.aim_q is q and not ref.aim_jump.any()
    assert ref.head(3).reachable.shape == (3,)
    with pytest.raises(ValueError, match="^reachable:"):
        AimReference(t, q, q, q, np.zeros((5, 2)), np.zeros((5, 2)), None, np.ones(4, bool))


def test_the_flipped_branch_is_outside_the_home_connected_workspace(design, refs):
    """Behind the mount the cold search finds nearer orientations with the platform rolled by ~180 deg,
    looking up; they are feasible, but no home-connected cell of the workspace map is next to them, so
    the aim, which moves only along feasible paths, stays upright (``CONVENTIONS.md``, "Workspace")."""
    ref = refs["behind_and_round"]
    k = np.flatnonzero(~ref.reachable)
    k = k[ref.reach_error[k] > math.radians(40.0)][::500]  # the aim held at the full-extension corner
    cold = nearest_feasible(design, _los(ref)[k])
    flipped = np.abs(np.angle(np.exp(1j * cold.q[:, 0]))) > 2.0
    assert flipped.all() and np.all(cold.error < ref.reach_error[k] - math.radians(10.0))
    m = pw.workspace_map(design, math.radians(2.0))
    g = m.grid
    for q in cold.q:
        i = np.argmin(np.abs(np.angle(np.exp(1j * (g.roll - q[0])))))
        j = np.argmin(np.abs(g.pitch - q[1]))
        n = np.argmin(np.abs(np.angle(np.exp(1j * (g.yaw - q[2])))))
        near = np.ix_([(i - 1) % g.roll.size, i, (i + 1) % g.roll.size], range(max(j - 1, 0), j + 2),
                      [(n - 1) % g.yaw.size, n, (n + 1) % g.yaw.size])
        assert m.feasible[near].any() and not m.reachable[near].any()
