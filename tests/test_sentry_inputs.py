"""The sentry's entry points against bad or unfinishable input (issue 17): an infeasible start pose, a control
period that cannot be finished, wrong objects, a reference of another scenario, the time metrics' sample
accounting, very short tracks, the trajectory CSV's times, NumPy numbers in a Scenario."""

import contextlib
import csv
import dataclasses
import io
import json
import math
import time

import numpy as np
import pytest

import parawrist.sentry.scenario as scenario_module
from parawrist.cli import main
from parawrist.design import Design
from parawrist.errors import UnreachableError
from parawrist.report.csv import CSV_FORMAT, TRAJECTORY_COLUMNS, trajectory_table, write_trajectory_csv
from parawrist.sentry.path import tab2_path
from parawrist.sentry.reference import (
    CONTROL_SAMPLE_BYTES,
    MAX_CONTROL_SAMPLES,
    AimReference,
    aim_reference,
    check_start_pose,
)
from parawrist.sentry.scenario import (
    KalmanOptions,
    Scenario,
    ScenarioRun,
    build_reference,
    run_scenario,
    scenario_metrics,
    sentry_design,
)
from parawrist.sentry.study import MAX_STUDY_BYTES, check_study, run_study, scenario_variants
from parawrist.sentry.track import Track

#: A 2 s walk 12 m in front of the mount (in reach): a reference in ~0.1 s.
SHORT = Track(np.array([0.0, 2.0]), np.array([[12.0, 2.0], [12.0, 4.0]]), name="short")
#: The issue's designs whose home pose is not feasible (the joint-angle limits; the mast).
BAD_DESIGNS = {
    "beta": ({"beta": [0.01, 0.01], "gravity": [0, 0, 9.81]}, ("joint angle of leg", "beta[", "0.573 deg")),
    "mast": ({"mast_radius": 0.5, "gravity": [0, 0, 9.81]}, ("collide", "mast_radius 0.5 m")),
}


@pytest.fixture(scope="module")
def design():
    return sentry_design()


@pytest.fixture(scope="module")
def short_ref(design):
    return build_reference(design, Scenario(track=SHORT))


@pytest.fixture(scope="module")
def warm(design):
    """The compiled feasibility check loaded once (its first call in a process loads numba, ~0.5 s)."""
    check_start_pose(design, (0.01, 0.0, 0.0))


def bad_design(tmp_path, name):
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(BAD_DESIGNS[name][0]), encoding="utf-8")
    return path, Design.from_json(str(path))


def sentry_cli(argv):
    """``parawrist sentry ARGV``: (status, stdout, stderr, seconds)."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["sentry", *argv])
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - t0


# ---------------------------------------------------------------------------- 1. an infeasible start pose
ENTRIES = {
    "run_scenario": lambda d: run_scenario("pid", Scenario(track=SHORT), design=d),
    "run_study": lambda d: run_study({"walking": Scenario(track=SHORT)}, ("pid",), design=d),
    "build_reference": lambda d: build_reference(d, Scenario(track=SHORT)),
    "aim_reference": lambda d: aim_reference(d, SHORT, 1e-3),
}


@pytest.mark.parametrize("entry", list(ENTRIES))
@pytest.mark.parametrize("name", list(BAD_DESIGNS))
def test_an_infeasible_start_pose_is_refused_at_once(tmp_path, warm, name, entry):
    """Before: 0.67-1.5 s of reference per control sample (the 2 s track: minutes; Tab. 2: hours)."""
    _, d = bad_design(tmp_path, name)
    t0 = time.perf_counter()
    with pytest.raises(UnreachableError) as info:
        ENTRIES[entry](d)
    assert time.perf_counter() - t0 < 0.5
    msg = str(info.value)
    assert msg.startswith(f"design {name!r}: the start pose q0 = (0.01, 0, 0) rad is not feasible: ")
    for words in BAD_DESIGNS[name][1]:
        assert words in msg, msg


@pytest.mark.parametrize("hi, words", [
    # q0's leg 2 (0.25416 m) past the stroke's end: was 154 s of reference, then closed_loop's start check
    (0.2535, ("leg 2 would be 0.25416 m long, outside the stroke [0.17, 0.2535] m",)),
    # q0 feasible, the home legs (0.25300 m) within the 2 mm margin: was a Design error of the shrunk stroke
    # with the roll schedule, and minutes of reference with a constant roll
    (0.2545, ("home pose needs legs of 0.25300 m", "2 mm margin of the stroke [0.17, 0.2545] m",
              "[0.172, 0.2525] m", "maximum at least 0.25500 m")),
])
@pytest.mark.parametrize("roll", ["schedule", 0.01])
def test_the_stroke_and_its_margin_are_named(design, warm, hi, words, roll):
    d = design.replace(stroke=(0.17, hi))
    t0 = time.perf_counter()
    with pytest.raises(UnreachableError) as info:
        run_scenario("pid", Scenario(track=SHORT, roll=roll), design=d)
    assert time.perf_counter() - t0 < 0.5
    for w in words:
        assert w in str(info.value), str(info.value)


def test_a_feasible_start_outside_the_margin_still_runs(design):
    """q0 feasible, the home legs inside the safe set, q0's leg 2 within the margin: a run (here one that fails
    by leaving the stroke), not a refusal."""
    run = run_scenario("pid", Scenario(track=SHORT), design=design.replace(stroke=(0.17, 0.2556)))
    assert run.metrics is not None and run.t.size > 0


@pytest.mark.parametrize("name", list(BAD_DESIGNS))
def test_the_cli_refuses_an_infeasible_design_file_at_once(tmp_path, warm, name):
    path, _ = bad_design(tmp_path, name)
    out = tmp_path / "never"
    for json_flag in ([], ["--json"]):
        code, stdout, err, secs = sentry_cli(["--design", str(path), "--out", str(out), *json_flag])
        assert code == 2 and stdout == "" and len(err.splitlines()) == 1 and "Traceback" not in err
        assert secs < 1.0
        msg = json.loads(err)["error"] if json_flag else err
        assert f"--design {path}: design {name!r}: the start pose q0" in msg
        assert not out.exists()
    code, _, err, _ = sentry_cli(["--study", "robustness", "--design", str(path), "--out", str(out)])
    assert code == 2 and len(err.splitlines()) == 1 and f"design {name!r}: the start pose" in err


# ---------------------------------------------------------------------------- 2. the control period and the work
@pytest.mark.parametrize("dt", [0, 0.0, -1e-3, math.nan, math.inf, -math.inf, True, None, "1e-3", np.bool_(True)])
def test_a_bad_dt_is_refused_naming_it(design, dt):
    with pytest.raises(ValueError, match="^dt: "):
        aim_reference(design, SHORT, dt)


def test_a_dt_too_short_to_finish_is_refused_saying_how_much(design):
    """Before: dt=1e-9 on Tab. 2 grew to 24 GB until the kernel killed it."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as info:
        aim_reference(design, tab2_path(), 1e-9)
    assert time.perf_counter() - t0 < 0.1
    msg = str(info.value)
    assert msg.startswith("dt: 1e-09 s over the track's 55.3715 s is 5.54e+10 control samples (about 55 TB")
    assert f"at most {MAX_CONTROL_SAMPLES:.3g}" in msg
    with pytest.raises(ValueError, match=r"^dt: 3 s is longer than the track .* at least two control samples"):
        aim_reference(design, SHORT, 3.0)


def test_the_other_samplers_check_their_period_too():
    from parawrist.sentry.path import reference_trajectory
    from parawrist.sentry.reference import noisy_fixes

    for dt in (1e-9, 0.0, True, np.bool_(True), None, math.nan):
        with pytest.raises(ValueError, match="^dt: "):
            reference_trajectory(tab2_path(), dt)
    with pytest.raises(TypeError, match="^path: expected a Track"):
        reference_trajectory(None, 1e-3)
    with pytest.raises(ValueError, match=r"^rate: 1e\+09 Hz over the track's 55.3715 s is 5.54e\+10 fixes"):
        noisy_fixes(tab2_path(), rate=1e9)
    assert reference_trajectory(tab2_path(), 1e-3)[0].size == 55372 and noisy_fixes(tab2_path())[0].size == 1385


def test_the_sample_cap_allows_a_one_hour_track_at_1khz(design):
    hour = Track(np.array([0.0, 3600.0]), np.array([[20.0, -10.0], [20.0, 10.0]]))
    assert Scenario(track=hour).target_track is hour  # 3.6e6 samples: allowed
    assert 3.6e6 * CONTROL_SAMPLE_BYTES < MAX_CONTROL_SAMPLES * CONTROL_SAMPLE_BYTES
    four = Track(np.array([0.0, 4 * 3600.0]), np.array([[20.0, -10.0], [20.0, 10.0]]))
    with pytest.raises(ValueError, match=r"^track, control_dt: the track of 14400 s at control_dt 0.001 s is "
                                         r"1.44e\+07 control samples \(about 14 GB"):
        Scenario(track=four)
    # before: accepted (5.5e7 physics steps, under the 1e8 of the simulator), 55 GB of arrays
    with pytest.raises(ValueError, match=r"^speed, control_dt: .* 5.54e\+07 control samples \(about 55 GB"):
        Scenario(control_dt=1e-6, physics_dt=1e-6)
    with pytest.raises(ValueError, match=r"^speed, control_dt: the path 77.5 m at 0.001 m/s"):
        Scenario(speed=1e-3)
    # a study keeps its runs: five variants of five controllers on a 1-hour track do not fit
    with pytest.raises(ValueError, match=r"^variants, controllers: the study would keep 25 runs .*about 21 GB"):
        check_study(scenario_variants(track=hour), ("kinematic", "pid", "fuzzy_pd", "fuzzy_smc", "computed_torque"),
                    design)
    sc, ctl = check_study({"walking": Scenario(track=hour)}, "pid", design)
    assert list(sc) == ["walking"] and ctl == ["pid"] and MAX_STUDY_BYTES >= 1e9


# ---------------------------------------------------------------------------- 3. wrong objects
WRONG = {
    "run_scenario-scenario-None": (lambda d, r: run_scenario("pid", None), "scenario"),
    "run_scenario-scenario-str": (lambda d, r: run_scenario("pid", "walking"), "scenario"),
    "run_scenario-controller-int": (lambda d, r: run_scenario(42, Scenario(track=SHORT)), "controller"),
    "run_scenario-reference-str": (lambda d, r: run_scenario("pid", Scenario(track=SHORT), reference="x"),
                                   "reference"),
    "run_scenario-reference-tuple": (lambda d, r: run_scenario("pid", Scenario(track=SHORT),
                                                               reference=(r.q, r.qd, r.qdd)), "reference"),
    "run_scenario-design-str": (lambda d, r: run_scenario("pid", Scenario(track=SHORT), design="paper-optimized"),
                                "design"),
    "run_study-variants-list": (lambda d, r: run_study(variants=[Scenario(track=SHORT)]), "variants"),
    "run_study-variants-value": (lambda d, r: run_study(variants={"a": "walking"}), "variants['a']"),
    "run_study-variants-key": (lambda d, r: run_study(variants={1: Scenario(track=SHORT)}), "variants"),
    "run_study-controllers-None": (lambda d, r: run_study({"a": Scenario(track=SHORT)}, [None]), "controllers"),
    "run_study-controllers-int": (lambda d, r: run_study({"a": Scenario(track=SHORT)}, 3), "controllers"),
    "run_study-progress": (lambda d, r: run_study({"a": Scenario(track=SHORT)}, ["pid"], progress=1), "progress"),
    "build_reference-scenario-None": (lambda d, r: build_reference(d, None), "scenario"),
    "aim_reference-path-None": (lambda d, r: aim_reference(d, None, 1e-3), "path"),
    "aim_reference-path-array": (lambda d, r: aim_reference(d, np.zeros((2, 3)), 1e-3), "path"),
    "aim_reference-design-None": (lambda d, r: aim_reference(None, SHORT, 1e-3), "design"),
    "aim_reference-fixes-int": (lambda d, r: aim_reference(d, SHORT, 1e-3, fixes=3), "fixes"),
    "aim_reference-kalman-list": (lambda d, r: aim_reference(d, SHORT, 1e-3, fixes=(r.t[:3], r.target_xy[:3]),
                                                             kalman=[1]), "kalman"),
}


@pytest.mark.parametrize("case", list(WRONG))
def test_a_wrong_object_is_a_type_error_naming_it_before_any_work(design, short_ref, monkeypatch, case):
    """Before: AttributeError from inside (``'NoneType' object has no attribute 'target_track'``, ...)."""
    def no_work(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    for name in ("aim_reference", "closed_loop", "tuned"):
        monkeypatch.setattr(scenario_module, name, no_work)
    monkeypatch.setattr("parawrist.sentry.reference.reach_track", no_work)
    fn, arg = WRONG[case]
    with pytest.raises(TypeError) as info:
        fn(design, short_ref)
    assert str(info.value).startswith(f"{arg}: expected "), str(info.value)


def test_unknown_controllers_are_refused_before_any_work(design, monkeypatch):
    monkeypatch.setattr(scenario_module, "aim_reference", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ValueError, match="^controllers: unknown 'lqr'"):
        run_study({"a": Scenario(track=SHORT)}, ("pid", "lqr"), design=design)
    with pytest.raises(ValueError, match="^controllers: name at least one controller"):
        run_study({"a": Scenario(track=SHORT)}, [], design=design)


# ---------------------------------------------------------------------------- 4. a reference of another scenario
OTHER = {
    "control period": (lambda d: (d, Scenario(track=SHORT, control_dt=2e-3, physics_dt=2e-3)),
                       "control period: 0.002 s, the scenario's 0.001 s"),
    "track": (lambda d: (d, Scenario(track=Track(SHORT.t, SHORT.xy * [1.0, -1.0]))),
              "track: positions xy differ from row 0: [12.0, -2.0] m, the scenario's [12.0, 2.0] m"),
    "track times": (lambda d: (d, Scenario(track=Track(SHORT.t + 0.5, SHORT.xy))), "track: times t differ"),
    "design": (lambda d: (d.replace(gravity=(0.0, 0.0, -9.81)), Scenario(track=SHORT)),
               "design: gravity (0.0, 0.0, -9.81)"),
    "mount height": (lambda d: (d, Scenario(track=SHORT, mount_height=4.0)), "mount height (mount_height): 4.0"),
    "roll": (lambda d: (d, Scenario(track=SHORT, roll=0.01)), "roll (roll): 0.01, the scenario's 'schedule'"),
    "noise": (lambda d: (d, Scenario(track=SHORT, noise=0.2)), "target fixes (noise, fix_rate, seed): 51 noisy"),
}


@pytest.mark.parametrize("case", list(OTHER))
def test_a_reference_of_another_scenario_is_refused(design, case):
    """Before: accepted (a 2 ms reference in a 1 ms loop reported the reference's times for half of them)."""
    make, words = OTHER[case]
    d, sc = make(design)
    ref = build_reference(d, sc)
    with pytest.raises(ValueError) as info:
        run_scenario("pid", Scenario(track=SHORT), design=design, reference=ref)
    msg = str(info.value)
    assert msg.startswith("reference: built for another scenario: ") and words in msg, msg


def test_a_reference_of_the_same_scenario_is_reused_as_before(design, short_ref):
    own = run_scenario("pid", Scenario(track=SHORT), design=design)
    again = run_scenario("pid", Scenario(track=SHORT), design=design, reference=short_ref)
    assert again.metrics == own.metrics
    renamed = Track(SHORT.t, SHORT.xy, name="another name")  # names are labels, not inputs
    assert run_scenario("pid", Scenario(track=renamed), design=design.replace(name="x"),
                        reference=short_ref).metrics == own.metrics
    wide = run_scenario("pid", Scenario(track=SHORT, fov_deg=5.0, realism="encoders"), design=design,
                        reference=short_ref)  # the field of view and the realism do not enter the reference
    assert wide.metrics is not None and wide.t.size == short_ref.t.size
    noisy = Scenario(track=SHORT, noise=0.2, seed=3)
    assert run_scenario("pid", noisy, design=design, reference=build_reference(design, noisy)).status == "ok"
    with pytest.raises(ValueError, match="other 51 noisy fixes than the scenario's"):
        run_scenario("pid", dataclasses.replace(noisy, seed=4), design=design, reference=build_reference(design, noisy))


def test_a_hand_made_reference_must_have_the_scenario_instants(design, short_ref):
    bare = dataclasses.replace(short_ref, source=None)
    assert run_scenario("pid", Scenario(track=SHORT), design=design, reference=bare).metrics == \
        run_scenario("pid", Scenario(track=SHORT), design=design, reference=short_ref).metrics
    half = short_ref.head(1001)
    twice = AimReference(half.t * 2, half.q, half.qd, half.qdd, half.target_xy, half.aim_xy)
    with pytest.raises(ValueError, match=r"^reference: 1001 samples from 0 to 2 s, not the scenario's 2001 control "
                                         r"instants every 0.001 s from 0 s"):
        run_scenario("pid", Scenario(track=SHORT), design=design, reference=twice)


# ---------------------------------------------------------------------------- 5. the time metrics' accounting
@pytest.mark.parametrize("length, dt", [(1.0, 1e-3), (1.0005, 1e-3), (0.7, 2e-3), (1.3, 5e-3), (0.9, 1e-2)])
def test_out_of_reach_time_is_at_most_the_duration(design, length, dt):
    """A target behind the mount the whole run.  Before: ``out_of_reach_s`` = 1.001 s in a 1 s run (every sample
    counted, the last one too)."""
    behind = Track(np.array([0.0, length]), np.array([[-10.0, 0.0], [-10.0, 0.1]]))
    run = run_scenario("pid", Scenario(track=behind, control_dt=dt, physics_dt=dt), design=design)
    m = run.metrics
    assert not run.reference.reachable.any()
    assert m["out_of_reach_s"] == m["duration_s"] == pytest.approx((run.t.size - 1) * dt, abs=1e-12)
    for key in ("lost_lock_s", "longest_lost_lock_s", "acquisition_time_s", "reacquisition_time_s"):
        assert m[key] is None or 0.0 <= m[key] <= m["duration_s"], key


def _synthetic(design, t, reach, e):
    n = t.size
    q = np.tile([0.0, -0.1, 0.0], (n, 1))
    z = np.zeros_like(q)
    xy = np.tile([10.0, 0.0], (n, 1))
    ref = AimReference(t, q, z, z, xy, xy, None, reach, np.where(reach, 0.0, 0.1), q)
    from parawrist.kinematics.inverse import ik

    return ScenarioRun(controller="hand", t=t, q=q, qd=z, command=z, tau=z, legs=ik(design, q), leg_speed=z,
                       saturated=np.zeros(n, bool), reference=ref, pointing_error=e, metrics=None, status="ok")


@pytest.mark.parametrize("start", [0.0, 1.0, 1.7e9])
@pytest.mark.parametrize("n, dt", [(3000, 1e-3), (701, 2e-3), (12, 0.1)])
def test_every_time_metric_counts_held_periods(design, start, n, dt):
    """Sample k holds from t_k to t_k+1; the last sample ends the run: each time metric is at most the run's
    duration, also with epoch times (where t[1] - t[0] differs from dt by rounding)."""
    t = start + np.arange(n) * dt
    half = n // 2
    duration = t[-1] - t[0]
    # the period the metrics take: t[1] - t[0], but the mean step where rounding distorts it (epoch times)
    step = t[1] - t[0] if start < 1e6 else duration / (n - 1)
    in_view = np.full(n, 1e-3)
    # out of reach from the middle to the end
    gone = np.arange(n) < half
    m = scenario_metrics(design, _synthetic(design, t, gone, in_view), hold=2 * dt)
    assert m["duration_s"] == duration
    assert m["out_of_reach_s"] == pytest.approx(min((n - 1 - half) * step, duration), abs=1e-12)
    assert m["out_of_reach_s"] <= duration
    # in reach, out of view from the middle to the end: lost lock
    lost = scenario_metrics(design, _synthetic(design, t, np.ones(n, bool), np.where(gone, 1e-3, 0.5)),
                            hold=2 * dt)
    assert lost["lost_lock_s"] == lost["longest_lost_lock_s"] == \
        pytest.approx(min((n - 1 - half) * step, duration), abs=1e-12)
    assert lost["lost_lock_s"] <= duration and lost["longest_lost_lock_s"] <= duration
    # out of reach throughout: exactly the duration, never a sample more
    everything = scenario_metrics(design, _synthetic(design, t, np.zeros(n, bool), in_view), hold=2 * dt)
    assert everything["out_of_reach_s"] <= duration and everything["out_of_reach_s"] == pytest.approx(duration)


# ---------------------------------------------------------------------------- 6. very short tracks
@pytest.mark.parametrize("length", [1e-9, 1e-6, 1e-3, 5e-3, 0.4])
def test_a_track_shorter_than_the_acquisition_hold_is_refused(length):
    """Before: 1 ns - 1 ms tracks ran (one sample) with empty metrics and exit status 0."""
    tr = Track(np.array([0.0, length]), np.array([[12.0, 2.0], [12.0, 2.001]]))
    with pytest.raises(ValueError, match=rf"^track: the track spans only {length:.3g} s .* must span at least 0.5 s"):
        Scenario(track=tr)
    with pytest.raises(ValueError, match=r"^control_dt: .* at least 1.6 s \(the longer of 2 control periods of 0.8 s"):
        Scenario(track=Track(np.array([0.0, 1.0]), SHORT.xy), control_dt=0.8, physics_dt=0.8)


def test_a_track_of_the_acquisition_hold_runs_with_its_metrics(design):
    tr = Track(np.array([0.0, 0.6]), np.array([[12.0, 2.0], [12.0, 2.5]]))
    m = run_scenario("pid", Scenario(track=tr), design=design).metrics
    assert m["duration_s"] == pytest.approx(0.6) and m["status"] == "ok"


@pytest.mark.parametrize("text", ["t,x,y\n0,12,2\n1e-9,12,2.001\n", "t,x,y\n0,12,2\n0.001,12,2.001\n"])
def test_the_cli_refuses_a_short_track_file(tmp_path, text):
    track = tmp_path / "short.csv"
    track.write_text(text, encoding="utf-8")
    out = tmp_path / "never"
    code, stdout, err, _ = sentry_cli(["--track", str(track), "--out", str(out), "--controllers", "pid", "--json"])
    assert code == 2 and stdout == "" and len(err.splitlines()) == 1
    msg = json.loads(err)["error"]
    assert msg.startswith(f"parawrist sentry: --track {track}: the track spans only ") and "at least 0.5 s" in msg
    assert not out.exists()


# ---------------------------------------------------------------------------- 7. the trajectory CSV's times
def test_epoch_times_keep_every_distinct_time(design, tmp_path):
    """Before: t ~ 1.7e9 s with 9 digits: 1 distinct ``t`` in the 1,600 rows of this run."""
    tr = Track(np.array([1.7e9, 1.7e9 + 1.6]), np.array([[12.0, 2.0], [12.0, 4.0]]))
    run = run_scenario("pid", Scenario(track=tr), design=design)
    for every in (1, 10):
        path = write_trajectory_csv(run, tmp_path / f"epoch_{every}.csv", every=every)
        with open(path, encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        t = np.array([float(r["t"]) for r in rows])
        assert len(rows) == run.t[::every].size and np.unique(t).size == len(rows)
        np.testing.assert_array_equal(t, run.t[::every])  # 17 digits: exact
        assert float(rows[1]["roll"]) == float(CSV_FORMAT % run.q[every, 0])  # the other columns as before


def test_an_ordinary_csv_is_byte_identical(design, tmp_path):
    tr = Track(np.array([1.0, 3.0]), np.array([[12.0, 2.0], [12.0, 4.0]]))  # from t = 1 s, as a track file
    for run in (run_scenario("pid", Scenario(track=tr), design=design),
                run_scenario("pid", Scenario(track=SHORT), design=design)):
        table = trajectory_table(run)
        old = ",".join(TRAJECTORY_COLUMNS) + "\n" + "\n".join(",".join([CSV_FORMAT] * len(TRAJECTORY_COLUMNS)) % tuple(r)
                                                             for r in table.tolist()) + "\n"
        path = write_trajectory_csv(run, tmp_path / "run.csv")
        with open(path, encoding="utf-8") as fh:
            assert fh.read() == old


# ---------------------------------------------------------------------------- 8. NumPy numbers in a Scenario
@pytest.mark.parametrize("field, value, plain", [
    ("control_dt", np.float32(1e-3), 1e-3), ("physics_dt", np.float64(1e-3), 1e-3), ("seed", np.int64(3), 3),
    ("mount_height", np.int64(3), 3), ("speed", np.float32(1.4), 1.4), ("roll", np.float32(0.01), 0.01),
    ("fov_deg", np.float16(2.0), 2.0), ("noise", np.float64(0.2), 0.2), ("fix_rate", np.int32(25), 25),
    ("mass_error", np.float32(-0.2), -0.2), ("target_height", np.float32(1.2), 1.2),
    ("turn_angle_deg", np.int64(20), 20), ("q0", (np.float32(0.01), np.int64(0), 0.0), (0.01, 0, 0.0)),
    ("q0", np.array([0.01, 0.0, 0.0]), (0.01, 0.0, 0.0)),
])
def test_numpy_numbers_are_numbers(field, value, plain):
    """Before: ``np.float32`` and ``np.int64`` refused (``expected a number``)."""
    sc = Scenario(**{field: value})
    assert getattr(sc, field) == plain and type(getattr(sc, field)) is type(plain)
    assert sc == Scenario(**{field: plain}) and hash(sc) == hash(Scenario(**{field: plain}))
    json.dumps(sc.summary())  # plain JSON
    assert KalmanOptions(lead=np.float32(0.1), accel_psd=np.int64(2)) == KalmanOptions(lead=0.1, accel_psd=2)


@pytest.mark.parametrize("field, value", [
    ("mount_height", True), ("mount_height", np.bool_(True)), ("mount_height", "3"), ("mount_height", math.nan),
    ("control_dt", np.float32("nan")), ("roll", np.bool_(False)), ("seed", np.float64(3.0)), ("q0", (True, 0, 0)),
    ("q0", (np.bool_(True), 0.0, 0.0)), ("speed", np.str_("1.4")), ("fov_deg", np.complex128(1.0)),
])
def test_bools_strings_and_nan_are_still_refused(field, value):
    with pytest.raises(ValueError, match=f"^{field}: "):
        Scenario(**{field: value})
