"""Target tracks (``CONVENTIONS.md`` "Target tracks"): the Track type, track files, turns, scenarios on
a user's track, and the default (Tab. 2) scenario unchanged."""

import json
import math
import os
import pickle

import numpy as np
import pytest

import parawrist as pw
from parawrist.aiming import TAB2_POINTS
from parawrist.control.controllers import CONTROLLERS
from parawrist.sentry.path import IntruderPath, tab2_path
from parawrist.sentry.scenario import Scenario, build_reference, run_scenario, scenario_metrics, sentry_design
from parawrist.sentry.study import VARIANTS, scenario_variants
from parawrist.sentry.track import TURN_ANGLE_DEG, Track, read_track_csv
from parawrist.tolerances import ACQUISITION_HOLD

BASE = os.path.join(os.path.dirname(__file__), "data", "sentry_walking_metrics_base.json")  # before tracks existed
#: Metrics added since that reference was taken (not in it).
NEW_KEYS = ("chatter_fraction", "chatter_fraction_run", "lost_lock_s", "longest_lost_lock_s", "out_of_reach_fraction",
            "rejected_fixes")
TURN_KEYS = ("rms_error_at_turns_mrad", "max_error_at_turns_deg")


@pytest.fixture(scope="module")
def design():
    return sentry_design()


def write(tmp_path, text, name="track.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


# ---------------------------------------------------------------------------- track files
def test_a_file_without_z(tmp_path):
    path = write(tmp_path, "t,x,y\n0,20,-10\n5,20,-3\n14.2857,20,10\n\n")  # a trailing blank line is fine
    tr = read_track_csv(path)
    np.testing.assert_array_equal(tr.t, [0.0, 5.0, 14.2857])
    np.testing.assert_array_equal(tr.xy, [[20, -10], [20, -3], [20, 10]])
    assert tr.z is None and tr.name == "track.csv" and (tr.start, tr.end) == (0.0, 14.2857)
    np.testing.assert_array_equal(tr.aim_height([0.0, 3.0]), [1.5, 1.5])  # the default aim height
    assert not tr.t.flags.writeable and not tr.xy.flags.writeable


def test_a_file_with_z_in_any_column_order(tmp_path):
    path = write(tmp_path, "\ufeff y , t, z ,x\n-10, 2, 1.0, 20\n10, 12, 2.0, 20\n")  # BOM, spaces, any order
    tr = read_track_csv(path, name="mine")
    np.testing.assert_array_equal(tr.t, [2.0, 12.0])
    np.testing.assert_array_equal(tr.xy, [[20, -10], [20, 10]])
    np.testing.assert_array_equal(tr.z, [1.0, 2.0])
    np.testing.assert_allclose(tr.aim_height(7.0), 1.5)
    np.testing.assert_allclose(tr.position(7.0), [20.0, 0.0])
    np.testing.assert_allclose(tr.position([0.0, 20.0]), [[20, -10], [20, 10]])  # held before / after
    np.testing.assert_allclose(tr.velocity([2.0, 11.9, 12.0]), [[0, 2], [0, 2], [0, 0]])
    assert tr.name == "mine" and tr.summary()["has_z"] and tr.duration == 10.0


# rows are numbered as in a spreadsheet: the header is row 1
MALFORMED = {
    "nan": ("t,x,y\n0,1,2\n1,nan,2\n2,3,4\n", "row 3, column x: not finite"),
    "inf": ("t,x,y,z\n0,1,2,1\n1,2,2,1\n2,3,4,inf\n", "row 4, column z: not finite"),
    "t_repeated": ("t,x,y\n0,1,2\n1,2,2\n1,3,4\n", "row 4: t = 1 s is not after"),
    "t_decreasing": ("t,x,y\n0,1,2\n1,2,2\n0.5,3,4\n", "row 4: t = 0.5 s is not after"),
    "missing_column_header": ("t,x\n0,1\n1,2\n", "row 1: missing column y"),
    "missing_cell": ("t,x,y\n0,1,2\n1,2\n", "row 3: missing column y"),
    "empty_cell": ("t,x,y,z\n0,1,2,1\n1,2,3,\n", "row 3: missing column z"),
    "extra_cell": ("t,x,y\n0,1,2\n1,2,3,4\n", "row 3: 4 cells, the header has 3"),
    "empty": ("", "empty file"),
    "blank_lines_only": ("\n\n", "empty file"),
    "header_only": ("t,x,y\n", "no rows after the header"),
    "one_row": ("t,x,y\n0,1,2\n", "only one row"),
    "non_numeric": ("t,x,y\n0,1,2\n1,two,3\n", "row 3, column x: not a number: 'two'"),
    "unknown_column": ("t,x,y,speed\n0,1,2,3\n1,2,3,4\n", "row 1: unknown column 'speed'"),
    "duplicate_column": ("t,x,y,x\n0,1,2,3\n1,2,3,4\n", "row 1: column 'x' appears twice"),
    "negative_z": ("t,x,y,z\n0,1,2,1\n1,2,3,-0.5\n", "row 3, column z: -0.5 m is not a height"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_files_are_refused_naming_file_and_row(tmp_path, case):
    text, msg = MALFORMED[case]
    path = write(tmp_path, text, name=f"{case}.csv")
    with pytest.raises(ValueError) as e:
        read_track_csv(path)
    line = str(e.value)
    assert "\n" not in line and path in line and msg in line, line


def test_an_unreadable_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="nope.csv: cannot be read"):
        read_track_csv(tmp_path / "nope.csv")
    with pytest.raises(ValueError, match="cannot be read"):
        read_track_csv(tmp_path)  # a directory
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00t,x")
    with pytest.raises(ValueError, match="bin.csv"):
        read_track_csv(tmp_path / "bin.csv")


# ---------------------------------------------------------------------------- the Track type
def test_track_validation_names_the_field():
    xy = [[1.0, 2.0], [3.0, 4.0]]
    for kw, field in (({"t": [0.0]}, "t"), ({"t": [0.0, np.nan]}, "t"), ({"t": [1.0, 1.0]}, "t"),
                      ({"xy": [[1.0, 2.0]]}, "xy"), ({"xy": [[1.0, np.inf], [3.0, 4.0]]}, "xy"),
                      ({"z": [1.0]}, "z"), ({"z": [1.0, -1.0]}, "z"), ({"t": "ab"}, "t")):
        args = {"t": [0.0, 1.0], "xy": xy, **kw}
        with pytest.raises(ValueError, match=rf"^{field}:"):
            Track(**args)
    for kw, field in (({"speed": 0.0}, "speed"), ({"speed": np.nan}, "speed"), ({"speed": True}, "speed"),
                      ({"t0": np.inf}, "t0"), ({"points": [[0.0, 0.0]]}, "points"),
                      ({"points": [[0.0, 0.0], [0.0, 0.0]]}, "points")):
        args = {"points": xy, "speed": 1.0, **kw}
        with pytest.raises(ValueError, match=rf"^{field}:"):
            Track.from_waypoints(**args)


def test_a_track_is_a_frozen_hashable_value():
    a = Track.from_waypoints([[0, 0], [3, 4]], 1.0, z=2.0, t0=10.0)
    b = Track.from_waypoints([[0, 0], [3, 4]], 1.0, z=2.0, t0=10.0)
    np.testing.assert_array_equal(a.t, [10.0, 15.0])
    np.testing.assert_array_equal(a.z, [2.0, 2.0])
    assert a == b and hash(a) == hash(b) and a != Track.from_waypoints([[0, 0], [3, 4]], 1.0)
    assert pickle.loads(pickle.dumps(a)) == a
    with pytest.raises(AttributeError):
        a.t = np.zeros(2)  # type: ignore[misc]
    with pytest.raises(ValueError):
        a.xy[0, 0] = 1.0


def test_track_against_the_former_intruder_path_on_tab2():
    # the former IntruderPath's formulas, verbatim: waypoint times and positions
    for speed in (1.4, 5.0):
        pts = TAB2_POINTS[:, :2]
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        tw = np.concatenate([[0.0], np.cumsum(seg)]) / speed
        t = np.arange(int(np.floor(seg.sum() / speed / 1e-3)) + 1) * 1e-3
        old = np.stack([np.interp(t, tw, pts[:, 0]), np.interp(t, tw, pts[:, 1])], axis=-1)
        for tr in (tab2_path(speed), IntruderPath(pts, speed), Track.from_waypoints(pts, speed)):
            np.testing.assert_array_equal(tr.waypoint_times, tw)
            np.testing.assert_array_equal(tr.position(t), old)  # the same positions, bit for bit
            assert tr.duration == seg.sum() / speed and tr.start == 0.0
            np.testing.assert_array_equal(tr.points, pts)
            assert tr.length == pytest.approx(77.52, abs=0.01) and tr.speed == pytest.approx(speed)
            v = tr.velocity(t[:-1])
            np.testing.assert_allclose(np.linalg.norm(v, axis=1), speed, rtol=1e-12)


def test_turns_of_a_zigzag():
    # legs heading +-30 deg off +X alternately (60 deg changes), then a 10 deg bend (not a turn), a stop
    # (the same point twice) and a reversal after it
    h = np.radians([30, -30, 30, -30, -20])
    pts = [np.zeros(2)]
    for a in h:
        pts.append(pts[-1] + 2.0 * np.array([math.cos(a), math.sin(a)]))
    pts.append(pts[-1])  # stand still for 1 s
    pts.append(pts[-1] - 2.0 * np.array([math.cos(h[-1]), math.sin(h[-1])]))  # back the way it came
    t = np.array([0.0, 1, 2, 3, 4, 5, 6, 7])
    tr = Track(t, np.array(pts))
    tt, dh = tr.heading_changes()
    np.testing.assert_allclose(tt, [1, 2, 3, 4, 6])  # the reversal is dated when it moves again
    np.testing.assert_allclose(np.degrees(dh[:4]), [-60, 60, -60, 10], atol=1e-9)
    assert abs(np.degrees(abs(dh[4])) - 180.0) < 1e-9
    np.testing.assert_allclose(tr.turns(), [1, 2, 3, 6])  # more than 20 deg
    np.testing.assert_allclose(tr.turns(5.0), [1, 2, 3, 4, 6])
    assert TURN_ANGLE_DEG == 20.0
    assert Track.from_waypoints([[0, 0], [5, 0], [10, 0]], 1.0).turns().size == 0  # straight: no turn
    # Tab. 2: the points where it turns by more than 20 deg (2, 3, 4, 7, 8, 9); any change: points 2-11
    tp = tab2_path()
    np.testing.assert_array_equal(tp.turns(), tp.t[[1, 2, 3, 6, 7, 8]])
    np.testing.assert_array_equal(tp.turns(0.0), tp.t[1:-1])


# ---------------------------------------------------------------------------- scenarios on a user's track
def _arc(radius=10.0, a0=-30.0, a1=60.0, speed=1.4, n=50):
    ang = np.radians(np.linspace(a0, a1, n))
    t = np.linspace(0.0, radius * np.radians(a1 - a0) / speed, n)
    return Track(t, radius * np.stack([np.cos(ang), np.sin(ang)], axis=-1), name="arc")


USER_TRACKS = {
    # a straight walk 20 m in front of the mount, across it
    "straight_20m": lambda tmp: Track.from_waypoints([[20.0, -10.0], [20.0, 10.0]], 1.4, name="straight"),
    # a 90 deg arc around the mount at 10 m (a full circle leaves the wrist's yaw range)
    "arc_10m": lambda tmp: _arc(),
    # a zigzag with its own aim heights, read from a file, starting at t = 2 s
    "zigzag_file": lambda tmp: read_track_csv(write(tmp, "t,x,y,z\n2,15,5,1.0\n6,12,0,1.5\n10,15,-5,2.0\n"
                                                         "14,12,-10,1.5\n", "zig.csv")),
}


@pytest.mark.parametrize("name", list(USER_TRACKS))
def test_every_controller_runs_on_a_user_track(design, tmp_path, name):
    track = USER_TRACKS[name](tmp_path)
    sc = Scenario(track=track)
    ref = build_reference(design, sc)
    assert pw.feasible(design, ref.q).ok.all()  # the track stays inside the wrist's reach
    assert ref.t[0] == track.start and abs(ref.t[-1] - track.end) < sc.control_dt  # from its first time to its last
    np.testing.assert_allclose(ref.target_xy, track.position(ref.t))
    json.dumps(sc.summary())  # the summary stays plain JSON
    assert sc.summary()["track"]["rows"] == track.t.size
    for c in CONTROLLERS:
        run = run_scenario(c, sc, design=design, reference=ref)
        m = run.metrics
        assert run.status == "ok" and m["status"] == "ok", (c, run.status)
        assert run.track is track
        assert m["duration_s"] == pytest.approx(track.duration, abs=sc.control_dt)
        # (the actuator limits on any track are the safety layer's, a later item)
        if track.turns().size == 0:  # turns come from the track itself
            assert m["rms_error_at_turns_mrad"] is None
        else:
            assert m["rms_error_at_turns_mrad"] is not None or m["acquisition_time_s"] is None
    if name == "zigzag_file":  # the aim heights of the file: the reference aims at them
        np.testing.assert_allclose(ref.target_z, track.aim_height(ref.t))
        los = pw.line_of_sight(ref.target_xy[:, 0], ref.target_xy[:, 1], target_height=1.0)
        run = run_scenario("pid", sc, design=design, reference=ref)
        wrong = pw.pointing_error(run.q, los)
        assert np.max(np.abs(wrong - run.pointing_error)) > 1e-3  # the error is not taken at 1.5 m


def test_the_scenario_options(design):
    tr = Track.from_waypoints([[20.0, -10.0], [20.0, 10.0]], 1.4)
    ref = build_reference(design, Scenario(track=tr))
    wide = run_scenario("pid", Scenario(track=tr, fov_deg=5.0), design=design, reference=ref).metrics
    narrow = run_scenario("pid", Scenario(track=tr, fov_deg=0.01), design=design, reference=ref).metrics
    assert wide["fov_fraction"] > narrow["fov_fraction"]
    assert wide["acquisition_time_s"] < narrow["acquisition_time_s"]
    high = build_reference(design, Scenario(track=tr, mount_height=4.0, target_height=1.0))
    assert np.all(high.q[-1000:, 1] < ref.q[-1000:, 1])  # looks further down
    zt = Track.from_waypoints([[20.0, -10.0], [20.0, 10.0]], 1.4, z=1.0)
    for kw, field in (({"fov_deg": 0.0}, "fov_deg"), ({"fov_deg": 100.0}, "fov_deg"), ({"turn_angle_deg": -1.0},
                      "turn_angle_deg"), ({"speed": 5.0, "track": tr}, "speed"), ({"track": "a.csv"}, "track"),
                      ({"track": zt, "target_height": 1.2}, "target_height")):
        with pytest.raises(ValueError, match=rf"^{field}:"):
            Scenario(**kw)
    long = Track(np.array([0.0, 1e6]), np.array([[10.0, 0.0], [10.0, 1.0]]))
    with pytest.raises(ValueError, match="physics steps"):
        Scenario(track=long)


def test_variants_on_a_track():
    tr = Track.from_waypoints([[20.0, -10.0], [20.0, 10.0]], 1.4)
    vs = scenario_variants(track=tr, mount_height=3.5, target_height=None)
    assert list(vs) == [v for v in VARIANTS if v != "running"]
    assert all(sc.track is tr and sc.mount_height == 3.5 and sc.target_height == 1.5 for sc in vs.values())
    assert vs["paper_roll"].roll == 0.01 and vs["noisy_fixes"].noise == 0.2
    assert scenario_variants(["walking"]) == {"walking": VARIANTS["walking"]}
    with pytest.raises(ValueError, match="^variants: 'running'"):
        scenario_variants(["running"], track=tr)
    with pytest.raises(ValueError, match="^variants: unknown 'jogging'"):
        scenario_variants(["jogging"])


# ---------------------------------------------------------------------------- the default scenario unchanged
#: Metrics that count samples, with their quantum in the units of the key: the times step by the
#: control period, the fractions by one sample in the fewest samples counted (after acquisition).
#: 1.5 quanta: a single sample crossing a threshold (the field of view, the force limit) by a last-bit
#: difference matches; two do not.
SAMPLE_TIMES = ("acquisition_time_s", "reacquisition_time_s", "out_of_reach_s")
SAMPLE_FRACTIONS = ("fov_fraction", "fov_fraction_after_acquisition", "saturated_fraction")


@pytest.fixture(scope="module")
def default_runs(design):
    """The default scenario (Tab. 2) for every controller: ``{name: (metrics, slack)}`` with the
    JSON round trip of the metrics as stored (without :data:`NEW_KEYS`) and one sample of slack for
    the metrics that count samples; names: each controller, ``"<c>@every_turn"`` (the metrics with
    every heading change as a turn) and ``"pid@turn_angle_0"`` (``Scenario(turn_angle_deg=0)``)."""
    sc = Scenario()
    assert sc.target_track == tab2_path(1.4) and sc.fov == math.radians(1.1)
    ref = build_reference(design, sc)

    def entry(run, metrics):
        m = {k: v for k, v in json.loads(json.dumps(metrics)).items() if k not in NEW_KEYS}
        dt = float(run.t[1] - run.t[0])
        n_after = run.t.size - round(((m["acquisition_time_s"] or 0.0) + ACQUISITION_HOLD + m["out_of_reach_s"]) / dt)
        return m, {**dict.fromkeys(SAMPLE_TIMES, 1.5 * dt), **dict.fromkeys(SAMPLE_FRACTIONS, 1.5 / n_after)}

    out = {}
    for c in CONTROLLERS:
        run = run_scenario(c, sc, design=design, reference=ref)
        out[c] = entry(run, run.metrics)
        out[f"{c}@every_turn"] = entry(run, scenario_metrics(design, run, turns=tab2_path().turns(0.0)))
    run = run_scenario("pid", Scenario(turn_angle_deg=0.0), design=design, reference=ref)
    out["pid@turn_angle_0"] = entry(run, run.metrics)
    return out


def stored_base():
    with open(BASE, encoding="utf-8") as fh:
        return json.load(fh)["controllers"]


def expected(base, name):
    """What run ``name`` of :func:`default_runs` must give: the stored metrics, but the two at the
    turns for the controllers' own runs (they now take the track's turns)."""
    c, _, how = name.partition("@")
    return base[c] if how else {k: v for k, v in base[c].items() if k not in TURN_KEYS}


def got(runs, name):
    m, slack = runs[name]
    return (m if "@" in name else {k: v for k, v in m.items() if k not in TURN_KEYS}), slack


@pytest.mark.stored_numbers
def test_default_scenario_metrics_unchanged(default_runs, stored_mismatches):
    """Tab. 2 is the default track: every metric as before (within the stored-number tolerance,
    ``STORED_REL_TOL`` in conftest.py: it was stored on another machine), but the two at the turns,
    which now take the track's turns (heading changes above 20 deg: Tab. 2 points 2, 3, 4, 7, 8, 9)
    where they took every waypoint (points 2-11); with every heading change (turn_angle_deg=0) those
    match too."""
    base = stored_base()
    assert set(base) == set(CONTROLLERS)
    bad = []
    for name in default_runs:
        m, slack = got(default_runs, name)
        bad += [name + line for line in stored_mismatches(m, expected(base, name), slack)]
    assert not bad, "\n".join(bad)


@pytest.mark.stored_numbers
def test_the_stored_comparison_catches_a_real_change(default_runs, stored_mismatches):
    """The tolerance lets last-bit effects through, not a change: the same comparison on the stored
    reference with one value moved (on the real metrics of the run)."""
    base = stored_base()
    m, slack = got(default_runs, "pid")

    def moved(key, value, index=None):
        b = json.loads(json.dumps(expected(base, "pid")))
        if index is None:
            b[key] = value(b[key])
        else:
            b[key][index] = value(b[key][index])
        return stored_mismatches(m, b, slack)

    assert not moved("rms_pointing_error_deg", lambda v: v)
    for rel in (1e-4, -1e-4, 1e-5):  # a change 10x the tolerance fails, on any key
        assert [x.split(":")[0] for x in moved("rms_pointing_error_deg", lambda v, r=rel: v * (1 + r))] == \
            ["/rms_pointing_error_deg"]
        assert [x.split(":")[0] for x in moved("rms_leg_error_mm", lambda v, r=rel: v * (1 + r), 2)] == \
            ["/rms_leg_error_mm[2]"]
    assert not moved("rms_pointing_error_deg", lambda v: v * (1 + 1e-7))  # within the tolerance
    # a metric that counts samples: one sample matches, two do not
    dt, n_after = 1e-3, 1.5 / slack["fov_fraction"]
    assert not moved("acquisition_time_s", lambda v: v + dt) and moved("acquisition_time_s", lambda v: v + 2 * dt)
    assert not moved("fov_fraction", lambda v: v - 1 / n_after) and moved("fov_fraction", lambda v: v - 2 / n_after)
    # anything but a float: exactly
    assert moved("status", lambda v: "failed") and moved("stroke_respected", lambda v: False)
    assert moved("reacquisition_time_s", lambda v: 0.0) and moved("peak_command_N", lambda v: None)
    assert moved("rms_euler_error_deg", lambda v: v[:2]) == ["/rms_euler_error_deg: 3 values, stored 2"]
