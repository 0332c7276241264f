"""The robustness study (issue 10, part 6): the battery's tracks, variant names with realism options,
the summary and its targets, serial == distributed, the ``sentry --study robustness`` command."""

import contextlib
import io
import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from parawrist.assessment import ROBUSTNESS_TARGETS, judge_robustness, realism_costs
from parawrist.cli import main
from parawrist.report.figures import chatter_steps, rolling_chatter
from parawrist.sentry.robustness import (
    FIXED_TRACKS,
    IDEAL,
    RobustnessTask,
    TaskRunner,
    battery,
    clip_track,
    random_walk,
    robustness_summary,
    run_robustness,
    run_task,
    track_pace,
)
from parawrist.sentry.scenario import Scenario, chatter_fraction, run_scenario, sentry_design
from parawrist.sentry.study import VARIANTS, scenario_variants, variant_parts
from parawrist.sentry.track import Track
from parawrist.tolerances import RANDOM_WALK_BEARING_DEG, RANDOM_WALK_RHO

SEED = 20261215


@pytest.fixture(scope="module")
def tracks():
    return battery(seed=SEED)


def _dense(tr, n=20001):
    t = np.linspace(tr.start, tr.end, n)
    return t, tr.position(t)


# ---------------------------------------------------------------------------- the battery
def test_battery_names_and_durations(tracks):
    assert list(tracks) == [*FIXED_TRACKS, "random_walk_0", "random_walk_1", "random_walk_2"]
    for name, tr in tracks.items():
        assert isinstance(tr, Track) and tr.name == name
        assert 10.0 <= tr.duration <= 40.0, (name, tr.duration)


def test_zigzag_sprint_is_a_7_m_s_zigzag(tracks):
    tr = tracks["zigzag_sprint"]
    v = tr.segment_lengths / np.diff(tr.t)
    np.testing.assert_allclose(v, 7.0, rtol=1e-12)
    assert track_pace(tr) == "sprint"
    _, dh = tr.heading_changes()
    assert dh.size == 5 and np.all(np.abs(dh) > math.radians(60)) and np.all(dh[1:] * dh[:-1] < 0)  # alternating


def test_close_pass_comes_within_3_m(tracks):
    _, p = _dense(tracks["close_pass"])
    rho = np.hypot(p[:, 0], p[:, 1])
    assert rho.min() <= 3.0 and rho.min() > 2.0  # within 3 m, not over the mount's foot
    assert track_pace(tracks["close_pass"]) == "walking"


def test_far_walk_reaches_60_m(tracks):
    _, p = _dense(tracks["far_walk"])
    rho = np.hypot(p[:, 0], p[:, 1])
    assert rho.max() == pytest.approx(60.0, abs=1e-9) and rho[0] < 15.0
    np.testing.assert_allclose(tracks["far_walk"].speed, 1.4)


def test_beside_and_behind_the_mount(tracks):
    for name, lo in (("beside", 90.0), ("behind", 135.0)):
        _, p = _dense(tracks[name])
        bearing = np.degrees(np.abs(np.arctan2(p[:, 1], p[:, 0])))
        assert bearing.max() > lo, name  # beside: abeam or behind; behind: well behind
        assert bearing.min() < 60.0, name  # starts (or returns) in front
    _, p = _dense(tracks["behind"])
    assert p[:, 0].min() < -5.0 and p[0, 0] > 0 and p[-1, 0] > 0  # round the back and out again


def test_stop_and_go_has_a_standing_segment(tracks):
    tr = tracks["stop_and_go"]
    t = np.arange(tr.start, tr.end, 0.01)
    speed = np.hypot(*tr.velocity(t).T)
    standing = speed == 0.0
    assert standing.any() and speed[0] > 1.0 and speed[-1] > 1.0
    k = np.flatnonzero(standing)
    assert t[k[-1]] - t[k[0]] == pytest.approx(6.0, abs=0.011) and np.all(np.diff(k) == 1)  # one 6 s stand


def test_random_walks_are_reproducible_by_seed():
    a, b = random_walk(SEED, 1), random_walk(SEED, 1)
    assert a == b
    assert a != random_walk(SEED + 1, 1) and a != random_walk(SEED, 2)
    assert battery(seed=SEED, n_random=2)["random_walk_1"] == a
    for k in range(5):
        tr = random_walk(SEED, k)
        _, p = _dense(tr, 2001)
        rho = np.hypot(p[:, 0], p[:, 1])
        assert 20.0 - 1e-9 <= tr.duration <= 30.0 + 1e-9
        assert rho.min() >= RANDOM_WALK_RHO[0] - 1e-9 and rho.max() <= RANDOM_WALK_RHO[1] + 1e-9
        assert np.degrees(np.abs(np.arctan2(p[:, 1], p[:, 0]))).max() <= RANDOM_WALK_BEARING_DEG + 1e-9


def test_quick_battery_and_clip():
    q = battery(seed=SEED, quick=True)
    assert list(q) == [*FIXED_TRACKS, "random_walk_0"]
    full = battery(seed=SEED, n_random=1)
    for n, tr in q.items():
        assert tr.duration == pytest.approx(6.0)
        t = np.linspace(0, 6, 61)
        np.testing.assert_allclose(tr.position(t), full[n].position(t), atol=1e-12)
    short = Track([0.0, 3.0], [[10.0, 0.0], [12.0, 0.0]])
    assert clip_track(short, 6.0) is short
    with pytest.raises(ValueError, match="duration"):
        clip_track(short, 0.0)
    with pytest.raises(ValueError, match="n_random"):
        battery(n_random=-1)
    with pytest.raises(ValueError, match="seed"):
        battery(seed=-1)


# ---------------------------------------------------------------------------- variant names
@pytest.mark.parametrize("name, parts", [
    ("walking", ("walking", "")),
    ("encoders", ("walking", "encoders")),
    ("latency+encoders", ("walking", "encoders+latency")),
    ("encoders+friction+latency", ("walking", "encoders+friction+latency")),
    ("running+encoders+friction+latency", ("running", "encoders+friction+latency")),
    ("friction+noisy_fixes", ("noisy_fixes", "friction")),
])
def test_variant_names_parse(name, parts):
    assert variant_parts(name) == parts
    sc = scenario_variants([name])[name]
    assert sc.realism == parts[1] and sc.speed == VARIANTS[parts[0]].speed
    assert sc.noise == VARIANTS[parts[0]].noise


@pytest.mark.parametrize("name, token", [
    ("encoder", "encoder"), ("walking+bogus", "bogus"), ("encoders+encoders", "encoders"),
    ("walking+running", "running"), ("encoders+", "''"), ("", "''"),
])
def test_bad_variant_names_name_the_token(name, token):
    with pytest.raises(ValueError, match="^variants: ") as e:
        scenario_variants([name])
    assert token in str(e.value)


def test_realism_variants_on_a_track_and_the_cli_names():
    tr = Track.from_waypoints([[20.0, -10.0], [20.0, 10.0]], 1.4)
    vs = scenario_variants(["walking", "encoders+latency"], track=tr)
    assert list(vs) == ["walking", "encoders+latency"] and vs["encoders+latency"].track == tr
    with pytest.raises(ValueError, match="running"):
        scenario_variants(["running+encoders"], track=tr)
    code, out, err = _cli(["sentry", "--variants", "walking+bogus", "--out", "/nonexistent/never", "--json"])
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    msg = json.loads(err)["error"]
    assert "--variants" in msg and "'bogus'" in msg


def _m(rms):
    return SimpleNamespace(metrics={"rms_pointing_error_deg": rms, "rms_pointing_error_mrad": rms and rms * 17.45,
                                    "acquisition_time_s": 0.5})


def test_realism_costs_against_the_base():
    study = SimpleNamespace(runs={
        "walking": {"pid": _m(0.004), "computed_torque": _m(0.003)},
        "encoders": {"pid": _m(0.006), "computed_torque": _m(0.0035)},
        "running+friction": {"pid": _m(0.01), "computed_torque": _m(0.02)},  # running not run: left out
        "paper_roll": {"pid": _m(0.005), "computed_torque": _m(0.004)},      # no realism: left out
    })
    costs = realism_costs(study)
    assert [c.variant for c in costs] == ["encoders"]
    c = costs[0]
    assert c.base == "walking" and c.realism == "encoders"
    assert c.best_base == "computed_torque" and c.best_variant == "computed_torque"
    assert c.best_delta_deg == pytest.approx(0.0005)
    assert c.per_controller["pid"][2] == pytest.approx(0.002)
    d = c.to_dict()
    assert d["per_controller"]["pid"]["delta_rms_deg"] == pytest.approx(0.002) and d["best_rms_deg"] == 0.0035


# ---------------------------------------------------------------------------- summary and targets
def _summary(**over):
    s = {"runs": 4, "aborted": {}, "not_run": [], "limit_violations": {},
         "max_chatter_fraction": {"pid": 0.001, "kinematic": 0.002}, "max_chatter_fraction_run": {},
         "best": {"walk": {IDEAL: {"controller": "pid", "rms_pointing_error_deg": 0.05, "pace": "walking",
                                   "runs_made": 2}},
                  "sprint": {IDEAL: {"controller": "pid", "rms_pointing_error_deg": 0.4, "pace": "sprint",
                                     "runs_made": 2}}},
         "out_of_reach_s": {}}
    s.update(over)
    return s


def test_robustness_targets_pass_and_fail():
    assert list(ROBUSTNESS_TARGETS) == ["aborted_runs", "limit_violations", "chatter", "walking_rms", "sprint_rms"]
    r = judge_robustness(_summary())
    assert all(v.passed is True for v in r.values()), {k: v.passed for k, v in r.items()}
    assert r["chatter"].controller == "kinematic" and r["chatter"].measured == 0.002
    r = judge_robustness(_summary(aborted={"walk/ideal/pid": "stroke"}, limit_violations={"a/ideal/b": ["x"]},
                                  max_chatter_fraction={"pid": 0.01, "kinematic": 0.002}))
    assert r["aborted_runs"].passed is False and r["aborted_runs"].measured == 1
    assert r["limit_violations"].passed is False and r["chatter"].passed is False  # 1 % is not below 1 %
    assert r["chatter"].all_runs_exceeding == ["pid"]
    best = _summary()["best"]
    best["walk"]["encoders"] = {"controller": None, "rms_pointing_error_deg": None, "pace": "walking",
                                "runs_made": 2}  # every run aborted: fails
    best["sprint"][IDEAL]["rms_pointing_error_deg"] = 0.51
    r = judge_robustness(_summary(best=best))
    assert r["walking_rms"].passed is False and r["walking_rms"].all_runs_exceeding == ["walk/encoders"]
    assert r["sprint_rms"].passed is False and r["sprint_rms"].measured == 0.51
    # runs that could not be made leave the verdict open (not a pass)
    best = _summary()["best"]
    best["walk"]["encoders"] = {"controller": None, "rms_pointing_error_deg": None, "pace": "walking",
                                "runs_made": 0}
    r = judge_robustness(_summary(best=best, not_run=["walk/encoders/pid", "walk/encoders/kinematic"]))
    assert r["walking_rms"].passed is None and r["aborted_runs"].passed is None


@pytest.fixture(scope="module")
def small():
    tr = {"zig": clip_track(battery()["zigzag_sprint"], 5.0), "walk": clip_track(random_walk(SEED, 0), 5.0)}
    return tr, run_robustness(tr, ("pid", "computed_torque"), realisms=(IDEAL,), seed=SEED)


def test_summary_against_the_runs(small):
    tr, study = small
    assert study.evaluation == {"mode": "serial", "workers": 1}
    direct = run_scenario("pid", Scenario(track=tr["walk"], seed=SEED))
    assert study.metrics["walk"][IDEAL]["pid"] == direct.metrics.to_dict()
    assert study.status["walk"][IDEAL]["pid"] == direct.status
    s = robustness_summary(study)
    assert s["runs"] == 4 and s["not_run"] == []
    for tn in tr:
        vals = {c: study.metrics[tn][IDEAL][c]["rms_pointing_error_deg"] for c in study.controllers
                if study.status[tn][IDEAL][c] == "ok"  # (computed torque may overshoot into a stroke end today)
                and study.metrics[tn][IDEAL][c]["rms_pointing_error_deg"] is not None}
        assert vals
        c = min(vals, key=vals.get)
        assert s["best"][tn][IDEAL] == {"controller": c, "rms_pointing_error_deg": vals[c], "pace": track_pace(tr[tn]),
                                        "runs_made": 2}
    assert s["aborted"] == {f"{tn}/{IDEAL}/{c}": study.status[tn][IDEAL][c] for tn in tr for c in study.controllers
                            if study.status[tn][IDEAL][c] != "ok"}
    for c in study.controllers:
        assert s["max_chatter_fraction"][c] == max(study.metrics[tn][IDEAL][c]["chatter_fraction"] for tn in tr)
    assert len(study.table()) == 4 and {r["pace"] for r in study.table()} == {"sprint", "walking"}


def test_serial_and_two_workers_give_identical_results(small):
    pytest.importorskip("distributed")
    tr, serial = small
    seen = []
    dist = run_robustness(tr, ("pid", "computed_torque"), realisms=(IDEAL,), seed=SEED, workers=2,
                          progress=lambda d, n, label: seen.append((d, n, label)))
    assert dist.evaluation["mode"] == "local"
    assert dist.metrics == serial.metrics and dist.status == serial.status
    assert [d for d, _, _ in seen] == [1, 2] and {lab for _, _, lab in seen} == {"zig/ideal", "walk/ideal"}


def test_a_task_with_realism():
    tr = clip_track(random_walk(SEED, 0), 2.0)
    task = RobustnessTask(tr.name, tr.t, tr.xy, None, "encoders+friction+latency", ("pid",), SEED)
    metrics, status, wall = run_task(task)
    assert status["pid"] == "ok" and metrics["pid"]["rms_pointing_error_deg"] is not None and wall["pid"] > 0
    ideal = run_task(task._replace(realism=IDEAL))[0]["pid"]
    assert metrics["pid"] != ideal  # the options change the run


def test_runner_and_study_options():
    with pytest.raises(ValueError, match="workers, scheduler"):
        TaskRunner(2, "tcp://localhost:1")
    with pytest.raises(ValueError, match="workers"):
        TaskRunner(0)
    with pytest.raises(ValueError, match="scheduler"):
        TaskRunner(scheduler="localhost")
    assert TaskRunner().map(abs, [-1, 2, -3]) == [1, 2, 3]
    with pytest.raises(ValueError, match="controllers"):
        run_robustness(controllers=("lqr",))
    with pytest.raises(ValueError, match="realisms"):
        run_robustness(realisms=("encoders+gps",))
    with pytest.raises(ValueError, match="tracks"):
        run_robustness({})


# ---------------------------------------------------------------------------- chatter figure helpers
def test_chatter_steps_agree_with_the_metric():
    rng = np.random.default_rng(SEED)
    tau = np.cumsum(rng.normal(0, 1, (400, 3)), axis=0)
    tau[200:260:2, 1] += 30.0  # a Nyquist limit cycle on leg 2: a 30 N reversal every step
    steps = chatter_steps(tau)
    assert steps[:2].sum() == 0 and steps[201:259].all()
    assert steps[2:].mean() == pytest.approx(chatter_fraction(tau, 0))
    assert steps[100:].mean() == pytest.approx(chatter_fraction(tau, 100))
    roll = rolling_chatter(tau, 50)
    assert roll[259] == pytest.approx(steps[210:260].mean()) and roll[0] == 0.0


# ---------------------------------------------------------------------------- the command
def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_cli_study_writes_its_files_and_keys(tmp_path):
    argv = ["sentry", "--study", "robustness", "--quick", "--controllers", "pid", "computed_torque", "--seed",
            str(SEED), "--json"]
    code, out, err = _cli([*argv, "--out", str(tmp_path / "a")])
    assert code == 0, err
    res = json.loads(out)
    assert set(res) >= {"robustness", "files"} and set(res["robustness"]) == {"summary", "table", "targets"}
    names = [os.path.basename(f) for f in res["files"]]
    assert names == ["robustness_tracks.png", "report.html", "timings.json", "robustness.json"]
    assert sorted(os.listdir(tmp_path / "a")) == sorted(names)
    with open(tmp_path / "a" / "robustness.json", encoding="utf-8") as fh:
        saved = json.load(fh)
    assert saved["summary"] == res["robustness"]["summary"] and saved["targets"] == res["robustness"]["targets"]
    assert list(saved["battery"]) == [*FIXED_TRACKS, "random_walk_0"] and saved["quick"] is True
    assert saved["realisms"] == [IDEAL, "encoders+friction+latency"] and saved["controllers"] == ["pid", "computed_torque"]
    rows = res["robustness"]["table"]
    assert len(rows) == 7 * 2 * 2 and res["robustness"]["summary"]["runs"] == 28
    assert set(saved["targets"]) == set(ROBUSTNESS_TARGETS)
    m = saved["runs"]["far_walk"][IDEAL]["pid"]
    assert m["status"] == "ok" and m["metrics"]["rms_pointing_error_deg"] < 0.1
    with open(tmp_path / "a" / "report.html", encoding="utf-8") as fh:
        page = fh.read()
    assert "data:image/png;base64," in page and "<h2>Every run</h2>" in page and "far_walk" in page
    assert 'src="http' not in page and "<link" not in page  # self-contained
    # the same command again: the same bytes
    code, _, err = _cli([*argv, "--out", str(tmp_path / "b")])
    assert code == 0, err
    for name in ("robustness.json", "report.html"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


@pytest.mark.parametrize("argv, option", [
    (["--study", "fragility"], "--study"),
    (["--study", "robustness", "--workers", "0"], "--workers"),
    (["--study", "robustness", "--workers", "2", "--scheduler", "tcp://localhost:1"], "--workers, --scheduler"),
    (["--study", "robustness", "--scheduler", "localhost"], "--scheduler"),
    (["--study", "robustness", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "0.5"], "--scheduler"),
    (["--study", "robustness", "--seed", "-1"], "--seed"),
    (["--study", "robustness", "--variants", "walking"], "--variants"),
    (["--study", "robustness", "--controllers", "lqr"], "--controllers"),
    (["--quick"], "--quick"),
    (["--workers", "2"], "--workers"),
])
def test_cli_bad_study_options_exit_2(tmp_path, argv, option):
    code, out, err = _cli(["sentry", *argv, "--out", str(tmp_path / "never"), "--json"])
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert option in json.loads(err)["error"]
    assert not (tmp_path / "never").exists()


def test_a_task_on_another_design():
    from parawrist.design import Design

    tr = clip_track(random_walk(SEED, 1), 2.0)
    other = sentry_design().replace(payload_mass=1.5, name="heavier")
    task = RobustnessTask(tr.name, tr.t, tr.xy, None, IDEAL, ("pid",), SEED, other.to_json())
    heavy = run_task(task)[0]["pid"]
    assert Design.from_json(task.design) == other
    assert heavy != run_task(task._replace(design=None))[0]["pid"]  # the design reached the worker
