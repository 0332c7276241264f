"""Issue 18: a run's ``status`` says when it failed (never acquired, acquired late, lost the lock, a branch
error), not ``ok``; a target never in reach is no failure; a track row straight under the mount is an
instant out of reach, not an error, and a row at the rotation centre is refused naming the file and row.

The runs are short tracks (3-10 s) with one controller: each takes a second or two once compiled.
"""

import contextlib
import io
import json
import math

import numpy as np
import pytest

import parawrist as pw
from parawrist.cli import main
from parawrist.control.controllers import tuned
from parawrist.errors import UnreachableError
from parawrist.sentry import scenario as scn
from parawrist.sentry.scenario import (
    ACQUIRE_WITHIN,
    BRANCH_ERROR,
    LATE_ACQUISITION,
    LOST_LOCK,
    LOST_LOCK_TOLERANCE,
    NOT_ACQUIRED,
    STATUS_OK,
    TRACKING_STATUSES,
    Scenario,
    acquirable_from,
    is_abort,
    run_scenario,
    sentry_design,
    status_parts,
    tracking_status,
)
from parawrist.sentry.track import Track

#: A short walk in front of the mount, always in reach (4.3 s).
FRONT = Track.from_waypoints([(16.0, 8.0), (16.0, 2.0)], 1.4, name="front")


# ---------------------------------------------------------------------------- the vocabulary
def test_tracking_status_vocabulary():
    good = {"acquisition_time_s": 0.6, "lost_lock_s": 0.0, "reacquisition_time_s": None}
    assert tracking_status(good, reach_start_s=0.0, end_s=10.0) == STATUS_OK
    # acquisition is judged from the target's first instant in reach, not from the run's start
    assert tracking_status(dict(good, acquisition_time_s=1.6), reach_start_s=0.0, end_s=10.0) == LATE_ACQUISITION
    assert tracking_status(dict(good, acquisition_time_s=1.6), reach_start_s=1.0, end_s=10.0) == STATUS_OK
    # never acquired: a failure only when the target was in reach long enough to acquire within the target
    never = dict(good, acquisition_time_s=None)
    assert tracking_status(never, reach_start_s=0.0, end_s=10.0) == NOT_ACQUIRED
    assert tracking_status(never, reach_start_s=9.0, end_s=10.0) == STATUS_OK
    assert tracking_status(never, reach_start_s=None, end_s=10.0) == STATUS_OK  # never in reach
    # lost lock beyond the tolerance, or a slow re-acquisition after a return into reach
    assert tracking_status(dict(good, lost_lock_s=LOST_LOCK_TOLERANCE), reach_start_s=0.0, end_s=10.0) == STATUS_OK
    assert tracking_status(dict(good, lost_lock_s=0.1), reach_start_s=0.0, end_s=10.0) == LOST_LOCK
    assert tracking_status(dict(good, reacquisition_time_s=1.5), reach_start_s=0.0, end_s=10.0) == LOST_LOCK
    assert tracking_status(dict(good, reacquisition_time_s=0.7), reach_start_s=0.0, end_s=10.0) == STATUS_OK
    # several at once: joined by "+" in the vocabulary's order
    both = tracking_status(dict(good, acquisition_time_s=1.6, lost_lock_s=0.2), reach_start_s=0.0, end_s=10.0,
                           branch_error=True)
    assert both == "branch_error+late_acquisition+lost_lock"
    assert status_parts(both) == (BRANCH_ERROR, LATE_ACQUISITION, LOST_LOCK) and not is_abort(both)
    assert status_parts("ok") == () and not is_abort("ok")
    abort = "leg 2 left its stroke at t = 3.2 s"
    assert is_abort(abort) and status_parts(abort) == (abort,)
    assert all(not is_abort(s) for s in TRACKING_STATUSES)
    assert ACQUIRE_WITHIN == pw.assessment.ACQUIRE_WITHIN == 1.0


# ---------------------------------------------------------------------------- runs forced to fail
def test_acquisition_is_judged_from_the_first_stretch_long_enough_to_acquire_in():
    t = np.arange(100) * 0.01  # 10 ms samples; the hold is 0.5 s
    r = np.zeros(100, dtype=bool)
    assert acquirable_from(t, r) is None
    r[5:45] = True  # 0.40 s in reach: too short to acquire
    r[60:] = True  # to the end (0.40 s left: the run ends, nothing more can be said)
    assert acquirable_from(t, r) == pytest.approx(0.60)
    r[60:] = False
    r[60:95] = True  # 0.35 s: too short as well
    assert acquirable_from(t, r) is None
    r[10:60] = True  # 0.05..0.60: 0.55 s
    assert acquirable_from(t, r) == pytest.approx(0.05)
    # and tracking_status then judges from there: 1.4 s after 0.05 is late, 1.4 s after 0.6 is not
    good = {"acquisition_time_s": 1.4, "lost_lock_s": 0.0, "reacquisition_time_s": None}
    assert tracking_status(good, reach_start_s=0.05, end_s=10.0) == LATE_ACQUISITION
    assert tracking_status(good, reach_start_s=0.60, end_s=10.0) == STATUS_OK


def test_good_run_is_ok_and_reports_reach():
    run = run_scenario("kinematic", Scenario(track=FRONT))
    m = run.metrics
    assert run.status == m["status"] == STATUS_OK
    assert m["acquisition_time_s"] < ACQUIRE_WITHIN and m["lost_lock_s"] == 0.0
    assert m["out_of_reach_s"] == 0.0 and m["out_of_reach_fraction"] == 0.0
    assert m["rejected_fixes"] is None  # exact fixes: no filter


def test_target_never_in_view_is_not_acquired():
    """A field of view no controller can hold the target in (1e-4 deg): reachable all along, never acquired."""
    run = run_scenario("kinematic", Scenario(track=FRONT, fov_deg=1e-4))
    assert run.metrics["acquisition_time_s"] is None and run.metrics["out_of_reach_s"] == 0.0
    assert run.status == run.metrics["status"] == NOT_ACQUIRED


def test_slow_controller_is_late():
    """The leg servo at 3 rad/s acquires after 1.3 s: late, and the status says so (at 8 rad/s: ok)."""
    design = sentry_design()
    slow = run_scenario(tuned("kinematic", design, 3.0), Scenario(track=FRONT))
    assert slow.metrics["acquisition_time_s"] > ACQUIRE_WITHIN
    assert slow.status == slow.metrics["status"] == LATE_ACQUISITION
    fast = run_scenario(tuned("kinematic", design, 8.0), Scenario(track=FRONT))
    assert fast.metrics["acquisition_time_s"] < ACQUIRE_WITHIN and fast.status == STATUS_OK


class _Flagged:
    """A closed-loop result whose branch monitor flagged a branch error (the name the estimator exposes)."""

    def __init__(self, res):
        self._res = res
        self.branch_error_detected = True

    def __getattr__(self, name):
        return getattr(self._res, name)


def test_branch_error_is_its_own_status(monkeypatch):
    real = scn.closed_loop
    monkeypatch.setattr(scn, "closed_loop", lambda *a, **k: _Flagged(real(*a, **k)))
    run = run_scenario("kinematic", Scenario(track=FRONT))
    assert run.status == run.metrics["status"] == BRANCH_ERROR
    monkeypatch.setattr(scn, "closed_loop", real)
    assert run_scenario("kinematic", Scenario(track=FRONT)).status == STATUS_OK  # without the flag


def test_target_never_in_reach_is_no_failure():
    """Behind the mount all along: nothing to acquire; ok, and the time out of reach says so."""
    behind = Track.from_waypoints([(-15.0, 2.0), (-15.0, -2.0)], 1.4, name="behind")
    run = run_scenario("kinematic", Scenario(track=behind))
    m = run.metrics
    assert not np.any(run.reference.reachable)
    assert m["acquisition_time_s"] is None and run.status == STATUS_OK
    assert m["out_of_reach_s"] == pytest.approx(m["duration_s"]) and m["out_of_reach_fraction"] == pytest.approx(1.0)


def test_report_summary_says_status_and_reach(tmp_path):
    """The report's summary names the runs that are not ok and the time out of reach."""
    csv = tmp_path / "front.csv"
    csv.write_text("t,x,y\n0,16,8\n4.3,16,2\n", encoding="utf-8")
    out = tmp_path / "out"
    code, res, err = _sentry(["--track", str(csv), "--variants", "walking", "--controllers", "kinematic",
                              "--fov-deg", "0.0001", "--out", str(out), "--no-figures"])
    assert code == 0, err
    assert res["variants"]["walking"]["kinematic"]["status"] == NOT_ACQUIRED
    page = (out / "report.html").read_text(encoding="utf-8")
    summary = page[page.index("id='summary'"):page.index("</section>", page.index("id='summary'"))]
    assert "Runs not ok (1): walking/kinematic: not_acquired." in summary
    assert "out of reach" in summary and "0 s (0 %)" in summary


# ---------------------------------------------------------------------------- under the mount
UNDER = "t,x,y\n0,10,0\n10,-10,0\n"  # the target walks straight under the mount at t = 5 s


def test_aim_angles_vertical_hold():
    x, y = np.array([1.0, 0.0, -1.0]), np.zeros(3)
    with pytest.raises(UnreachableError, match="straight below"):
        pw.aim_angles(x, y)
    q = pw.aim_angles(x, y, vertical="hold", roll=0.0)
    assert np.all(np.isfinite(q))
    assert q[1, 1] == -math.pi / 2 and q[1, 2] == q[0, 2]  # the vertical's pitch, the yaw held from before
    np.testing.assert_array_equal(q[[0, 2]], pw.aim_angles(x[[0, 2]], y[[0, 2]], roll=0.0))
    assert pw.aim_angles(0.0, 0.0, vertical="hold")[2] == 0.0  # no defined yaw at all: 0
    first = pw.aim_angles(np.array([0.0, 2.0]), np.array([0.0, 2.0]), vertical="hold")
    assert first[0, 2] == first[1, 2]  # none before: the one after
    from parawrist.aiming import vertical_aim
    np.testing.assert_array_equal(vertical_aim(x, y), [False, True, False])
    with pytest.raises(ValueError, match="vertical"):
        pw.aim_angles(1.0, 0.0, vertical="nearest")


def test_track_under_the_mount_runs():
    """``0,10,0 / 10,-10,0`` runs: the instant under the mount is out of reach, the metrics are sane."""
    track = Track(np.array([0.0, 10.0]), np.array([[10.0, 0.0], [-10.0, 0.0]]), name="under")
    run = run_scenario("kinematic", Scenario(track=track))
    k = int(np.flatnonzero(run.t == 5.0)[0])
    assert np.all(run.reference.target_xy[k] == 0.0)  # exactly under the mount
    assert not run.reference.reachable[k]
    m = run.metrics
    assert 0.0 < m["out_of_reach_s"] < m["duration_s"] and 0.0 < m["out_of_reach_fraction"] < 1.0
    assert np.all(np.isfinite(run.pointing_error)) and np.all(np.isfinite(run.reference.q))
    assert m["stroke_respected"] and m["force_limit_respected"] and m["speed_limit_respected"]
    assert not is_abort(run.status)  # it ran to the end
    # 1 mm to the side the same (it already ran before issue 18)
    aside = Track(np.array([0.0, 10.0]), np.array([[10.0, 1e-3], [-10.0, 1e-3]]))
    assert not is_abort(run_scenario("kinematic", Scenario(track=aside)).status)


def _sentry(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["sentry", *argv, "--json"])
    return code, (json.loads(out.getvalue()) if code == 0 else out.getvalue()), err.getvalue()


def test_cli_track_under_the_mount(tmp_path):
    csv = tmp_path / "under.csv"
    csv.write_text(UNDER, encoding="utf-8")
    code, res, err = _sentry(["--track", str(csv), "--variants", "walking", "--controllers", "kinematic",
                              "--out", str(tmp_path / "out"), "--no-figures"])
    assert code == 0, err
    m = res["variants"]["walking"]["kinematic"]
    assert m["out_of_reach_s"] > 0 and not is_abort(m["status"])
    rows = np.loadtxt(tmp_path / "out" / "trajectory_kinematic.csv", delimiter=",", skiprows=1)
    with open(tmp_path / "out" / "trajectory_kinematic.csv", encoding="utf-8") as fh:
        head = fh.readline().rstrip("\n").split(",")
    at5 = rows[np.argmin(np.abs(rows[:, 0] - 5.0))]
    assert at5[head.index("target_reachable")] == 0


def test_cli_row_at_the_rotation_centre_names_file_and_row(tmp_path):
    """A row whose aim point is P itself is a bad row: exit 2, one line naming the file and the row."""
    csv = tmp_path / "at_p.csv"
    csv.write_text("t,x,y,z\n0,10,0,3\n5,0,0,3\n10,-10,0,3\n", encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["sentry", "--track", str(csv), "--variants", "walking", "--controllers", "kinematic",
                     "--out", str(tmp_path / "out"), "--no-figures"])
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and out.getvalue() == "" and len(lines) == 1, err.getvalue()
    assert str(csv) in lines[0] and "data row 2 (t = 5 s)" in lines[0] and "rotation centre" in lines[0]
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match=r"^track: the segment from data row 1"):
        Scenario(track=Track(np.array([0.0, 10.0]), np.array([[10.0, 0.0], [-10.0, 0.0]])), target_height=3.0)
