"""The ``parawrist sentry`` command (paper §9, Tab. 2): outputs, units, report, errors, determinism.

Runs in-process through ``parawrist.cli.main``.  The end-to-end run uses the walking variant only
(every controller, figures on); the other runs use the short running variant (15.5 s of path) with
one controller.
"""

import argparse
import base64
import contextlib
import html
import io
import json
import math
import os
import re

import numpy as np
import pytest

import parawrist as pw
from parawrist.cli import main
from parawrist.cli import sentry as scli
from parawrist.control.controllers import CONTROLLERS
from parawrist.sentry.path import tab2_path
from parawrist.sentry.scenario import Scenario, run_scenario, sentry_design

HEADER = ("t,roll,pitch,yaw,roll_rate,pitch_rate,yaw_rate,tau_1,tau_2,tau_3,leg_1,leg_2,leg_3,"
          "ref_roll,ref_pitch,ref_yaw,target_x,target_y,pointing_error,target_reachable,anticipating")
COL = {name: j for j, name in enumerate(HEADER.split(","))}
PNG = b"\x89PNG\r\n\x1a\n"
METRICS_KEYS = {"scenario", "primary_variant", "controllers", "variants", "targets", "findings", "wall_s",
                "csv_columns", "files"}
FIGURES = ("fig6_pid.png", "fig8_ground_map.png", "fig9_fuzzy_pd.png", "fig11_fuzzy_smc.png",
           "pointing_error.png", "variants.png", "chatter.png", "forces.png", "legs.png", "leg_speed.png")


def sentry(argv):
    """Run ``sentry ARGV --json``; return (status, parsed stdout or None, stderr)."""
    argv = ["sentry", *argv, "--json"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    text = out.getvalue()
    return code, (json.loads(text) if code == 0 else text), err.getvalue()


def load_csv(path):
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture(scope="module")
def walking(tmp_path_factory):
    """The real command end to end on the walking variant: every controller, figures on."""
    out = tmp_path_factory.mktemp("sentry") / "out" / "sub"  # created by the command
    code, res, err = sentry(["--out", str(out), "--variants", "walking"])
    assert code == 0, err
    assert err == ""  # stderr is not a terminal here: no progress
    return out, res


# ---------------------------------------------------------------------------- JSON and metrics.json
def test_json_keys_and_metrics_file(walking):
    out, res = walking
    assert METRICS_KEYS <= set(res)
    assert set(res["controllers"]) == set(CONTROLLERS)
    assert set(res["variants"]) == {"walking"}
    assert res["primary_variant"] == "walking"
    for c, m in res["controllers"].items():
        assert m == res["variants"]["walking"][c]
        for key in ("acquisition_time_s", "rms_pointing_error_mrad", "rms_pointing_error_deg",
                    "max_pointing_error_deg", "rms_error_at_turns_mrad", "fov_fraction", "peak_leg_force_N",
                    "peak_leg_speed_m_s", "force_limit_respected", "speed_limit_respected",
                    "worst_condition_number_after_acquisition", "status"):
            assert key in m, (c, key)
        assert m["status"] == "ok"
    assert res["scenario"]["walking"] == scli.scenario_json(Scenario().summary())
    assert res["scenario"]["walking"]["q0_rad"] == [0.01, 0.0, 0.0] and "q0" not in res["scenario"]["walking"]
    assert isinstance(res["findings"], list) and all(isinstance(f, str) for f in res["findings"])
    assert res["csv_columns"]["pointing_error"] == "rad" and list(res["csv_columns"]) == HEADER.split(",")
    # every file written exists, metrics.json is last, nothing staged is left behind
    assert res["files"][-1] == str(out / "metrics.json")
    assert all(os.path.isfile(f) for f in res["files"])
    assert sorted(os.listdir(out)) == sorted(os.path.basename(f) for f in res["files"])
    # the file is the printed object without the wall times (in timings.json) and with names relative to DIR
    with open(out / "metrics.json", encoding="utf-8") as fh:
        saved = json.load(fh)
    assert saved == {**{k: v for k, v in res.items() if k != "wall_s"},
                     "files": [os.path.basename(f) for f in res["files"]]}
    with open(out / "timings.json", encoding="utf-8") as fh:
        assert json.load(fh) == {"wall_s": res["wall_s"]}
    assert res["files"][-2] == str(out / "timings.json")


def test_csv_files_one_per_controller(walking):
    out, res = walking
    csvs = sorted(os.path.basename(f) for f in res["files"] if f.endswith(".csv"))
    assert csvs == sorted(f"trajectory_{c}.csv" for c in CONTROLLERS)


# ---------------------------------------------------------------------------- CSV columns and units
@pytest.fixture(scope="module")
def pid_csv(walking):
    out, _ = walking
    header, a = load_csv(out / "trajectory_pid.csv")
    return header, a


def test_csv_header_and_time_axis(pid_csv):
    header, a = pid_csv
    assert header == HEADER
    assert a.shape[1] == 21
    t = a[:, COL["t"]]
    dt = 1e-3  # control period (Scenario.control_dt), s; the CSV keeps one row in 10 (100 Hz, CSV_DEFAULT_RATE)
    np.testing.assert_allclose(np.diff(t), 10 * dt, rtol=0, atol=1e-9)
    assert t[0] == 0.0
    duration = tab2_path(1.4).duration  # 77.5 m at 1.4 m/s, s
    assert a.shape[0] == math.floor(duration / dt) // 10 + 1
    # SI: the path starts at Tab. 2 point 1 (m), the reference at the initial roll 0.01 rad
    assert a[0, COL["target_x"]] == pytest.approx(30.8) and a[0, COL["target_y"]] == pytest.approx(20.8)
    assert a[-1, COL["target_x"]] == pytest.approx(2.0, abs=2e-3)
    assert a[-1, COL["target_y"]] == pytest.approx(-3.0, abs=3e-3)
    assert a[0, COL["ref_roll"]] == pytest.approx(0.01) and a[0, COL["roll"]] == pytest.approx(0.01)


def test_csv_pointing_error_is_the_barrel_line_of_sight_angle(pid_csv):
    _, a = pid_csv
    pitch, yaw = a[:, COL["pitch"]], a[:, COL["yaw"]]  # the barrel does not depend on roll
    # barrel u = R e_x with R = Rz(yaw) Ry(pitch) Rx(roll) (docs/conventions.md)
    u = np.stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=-1)
    # line of sight from P (3 m) to the aim point 1.5 m above the target: (X, -Y, 1.5) in the base frame
    los = np.stack([a[:, COL["target_x"]], -a[:, COL["target_y"]], np.full(a.shape[0], 1.5)], axis=-1)
    ang = np.arctan2(np.linalg.norm(np.cross(u, los), axis=-1), np.sum(u * los, axis=-1))
    np.testing.assert_allclose(a[:, COL["pointing_error"]], ang, rtol=0, atol=1e-8)
    # rad, not deg or mrad: the start is off by the 34 deg (0.6 rad) slew, the tracking well under the FOV
    assert a[0, COL["pointing_error"]] == pytest.approx(0.595, abs=0.01)
    assert np.median(a[:, COL["pointing_error"]]) < math.radians(1.1)


def test_csv_legs_are_the_ik_of_the_angles(pid_csv):
    _, a = pid_csv
    q = a[:, [COL["roll"], COL["pitch"], COL["yaw"]]]
    legs = a[:, [COL["leg_1"], COL["leg_2"], COL["leg_3"]]]
    np.testing.assert_allclose(legs, pw.ik(sentry_design(), q), rtol=0, atol=1e-8)
    assert np.all((legs >= 0.17 - 1e-9) & (legs <= 0.33 + 1e-9))  # metres, inside the stroke


def test_csv_matches_the_library_run_and_uses_the_held_command(pid_csv):
    _, a = pid_csv
    run = run_scenario("pid", Scenario())
    k = slice(None, None, 10)  # the rows of the 100 Hz CSV
    cols = lambda *names: a[:, [COL[n] for n in names]]  # noqa: E731
    np.testing.assert_allclose(cols("roll", "pitch", "yaw"), run.q[k], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(cols("roll_rate", "pitch_rate", "yaw_rate"), run.qd[k], rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(cols("ref_roll", "ref_pitch", "ref_yaw"), run.reference.q[k], rtol=1e-8, atol=1e-12)
    tau = cols("tau_1", "tau_2", "tau_3")
    np.testing.assert_allclose(tau, run.command[k], rtol=1e-8, atol=1e-7)  # N, the command held until the next row
    assert np.abs(tau).max() <= 100.0 + 1e-6  # the actuator limit
    assert not np.allclose(run.command[k], run.tau[k], rtol=0, atol=1e-7)  # (not the mean applied force)


# ---------------------------------------------------------------------------- figures and report
def test_figures_are_png(walking):
    out, res = walking
    pngs = [f for f in res["files"] if f.endswith(".png")]
    assert sorted(os.path.basename(f) for f in pngs) == sorted(FIGURES)
    for f in pngs:
        with open(f, "rb") as fh:
            data = fh.read()
        assert data.startswith(PNG) and len(data) > 10_000, f


def test_report_is_self_contained(walking):
    out, res = walking
    with open(out / "report.html", encoding="utf-8") as fh:
        page = fh.read()
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:|//)""", page, re.I)
    text = re.sub(r"base64,[A-Za-z0-9+/=]+", "base64,", page).lower()  # the markup, without the image data
    assert "http" not in text and "<link" not in text and "<script" not in text and "url(" not in text
    imgs = re.findall(r'<img[^>]*src="([^"]+)"', page)
    assert len(imgs) == len(FIGURES)
    for src in imgs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]).startswith(PNG)
    # the metrics table: every controller with its RMS pointing error as printed in metrics.json
    assert "acquisition (s)" in page and "RMS after acq. (mrad)" in page
    for c, m in res["controllers"].items():
        assert re.search(rf'<td class="l( best)?">{c}</td><td( class="best")?>{m["acquisition_time_s"]:.3f}</td>',
                         page)
        assert re.search(rf"<td( class=\"best\")?>{m['rms_pointing_error_mrad']:.3g}</td>", page)
    assert "Targets" in page and ("PASS" in page or "FAIL" in page)
    assert "How the controllers were tuned" in page
    assert res["findings"] and all(html.escape(f, quote=True) in page for f in res["findings"])
    assert "chatter after acq. (%)" in page and "chatter.png" in page  # the chatter column and figure


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("argv, option", [
    (["--variants", "walking", "sprinting"], "--variants"),
    (["--controllers", "pid", "lqr"], "--controllers"),
])
def test_unknown_names_are_errors(tmp_path, argv, option):
    out = tmp_path / "never"
    code, stdout, err = sentry(["--out", str(out), *argv])
    assert code == 2 and stdout == ""
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    msg = json.loads(lines[0])["error"]
    assert option in msg and ("sprinting" in msg or "lqr" in msg)
    assert not out.exists()  # nothing created for a bad option
    with pytest.raises(ValueError, match=option):
        scli.run(argparse.Namespace(out=str(out), variants=argv[1:] if option == "--variants" else None,
                                    controllers=argv[1:] if option == "--controllers" else None))


def test_out_not_writable_is_an_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, stdout, err = sentry(["--out", str(blocker / "out"), "--variants", "running", "--controllers", "pid"])
    assert code == 2 and stdout == ""
    assert "--out" in json.loads(err.splitlines()[0])["error"]
    with pytest.raises(ValueError, match="--out"):
        scli.run(argparse.Namespace(out=str(blocker)))


def test_failure_leaves_nothing_half_written(tmp_path, monkeypatch):
    from parawrist.report import html as rep

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(rep, "write_html_report", boom)
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("{}\n")  # a previous run
    (out / "keep.csv").write_text("x")
    with pytest.raises(RuntimeError, match="disk full"):
        scli.run(argparse.Namespace(out=str(out), variants=["running"], controllers=["pid"], figures=False))
    assert sorted(os.listdir(out)) == ["keep.csv", "metrics.json"]  # the CSV already made was staged, never moved in
    assert os.listdir(tmp_path) == ["out"]  # and the staging is gone


def test_a_directory_holding_other_files_is_refused(tmp_path):
    # the run replaces DIR whole: a directory that holds something else is not taken
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("x")
    code, stdout, err = sentry(["--out", str(out), "--variants", "running", "--controllers", "pid"])
    assert code == 2 and stdout == ""
    assert "--out" in json.loads(err.splitlines()[0])["error"] and "holds no parawrist run" in err
    assert os.listdir(out) == ["notes.txt"] and os.listdir(tmp_path) == ["mine"]


# ---------------------------------------------------------------------------- determinism, progress, options
def test_two_runs_give_identical_csv_bytes(tmp_path):
    args = ["--variants", "running", "--controllers", "pid", "fuzzy_smc", "--no-figures"]
    code1, r1, err1 = sentry(["--out", str(tmp_path / "a"), *args, "--progress"])
    code2, r2, err2 = sentry(["--out", str(tmp_path / "b"), *args])
    assert code1 == code2 == 0
    # progress: plain lines on stderr with --progress (stderr is not a terminal: the start and each quarter),
    # nothing otherwise
    lines = err1.splitlines()
    assert lines[0] == "sentry: started" and "2/2 runs" in lines[-1] and "done running/fuzzy_smc" in lines[-1]
    assert any("1/2 runs" in ln and "done running/pid" in ln for ln in lines)
    assert err2 == ""
    for name in ("trajectory_running_pid.csv", "trajectory_running_fuzzy_smc.csv"):
        with open(tmp_path / "a" / name, "rb") as fa, open(tmp_path / "b" / name, "rb") as fb:
            da, db = fa.read(), fb.read()
        assert da == db and da.startswith(HEADER.encode() + b"\n")
    # no walking variant: `controllers` reports the first variant run; no figures drawn
    assert r1["primary_variant"] == "running" and set(r1["controllers"]) == {"pid", "fuzzy_smc"}
    assert not [f for f in r1["files"] if f.endswith(".png")]
    assert os.path.isfile(tmp_path / "a" / "report.html")
    assert r1["variants"] == r2["variants"]
    _, a = load_csv(tmp_path / "a" / "trajectory_running_pid.csv")
    assert a.shape[0] == math.floor(tab2_path(5.0).duration / 1e-3) // 10 + 1  # one row every 10 ms


# ---------------------------------------------------------------------------- targets from the numbers
def test_targets_pass_and_fail_from_the_metrics():
    from types import SimpleNamespace

    from parawrist.assessment import targets
    from parawrist.sentry.study import SentryStudy

    def run(rms_deg, acq, force=True, speed=True):
        return SimpleNamespace(metrics={
            "rms_pointing_error_deg": rms_deg, "rms_pointing_error_mrad": None if rms_deg is None else
            1e3 * math.radians(rms_deg), "acquisition_time_s": acq, "force_limit_respected": force,
            "speed_limit_respected": speed})

    runs = {
        # the fastest-acquiring accurate controller is "b": "a" is more accurate but acquires too late
        "walking": {"a": run(0.01, 1.5), "b": run(0.08, 0.6), "c": run(None, None)},
        "running": {"a": run(0.2, 1.5), "b": run(0.6, 0.6), "c": run(None, None)},
        "noisy_fixes": {"a": run(0.3, 0.5), "b": run(0.3, 0.5, speed=False), "c": run(None, None)},
        "paper_roll": {"a": run(0.3, 0.5, force=False), "b": run(0.3, 0.5, force=False), "c": run(0.3, 0.5)},
    }
    variants = {"walking": Scenario(), "running": Scenario(speed=5.0), "noisy_fixes": Scenario(noise=0.2),
                "paper_roll": Scenario(roll=0.01)}
    tg = targets(SentryStudy(runs, {}, {}, variants))
    assert tg["walking_rms"]["controller"] == "b" and tg["walking_rms"]["passed"] is True   # 0.08 <= 0.1 deg
    assert tg["running_rms"]["controller"] == "b" and tg["running_rms"]["passed"] is False  # 0.6 > 0.5 deg
    assert tg["acquisition"]["measured"] == 0.6 and tg["acquisition"]["passed"] is True     # 0.6 < 1 s
    # limits: every controller in every variant
    assert tg["limits"]["passed"] is False
    assert tg["limits"]["measured"]["runs_exceeding"] == ["noisy_fixes/b", "paper_roll/a", "paper_roll/b"]
    assert tg["limits"]["variant"] == ["walking", "running", "noisy_fixes", "paper_roll"]
    # a variant not run: not judged
    tg = targets(SentryStudy({"walking": runs["walking"]}, {}, {}, {"walking": Scenario()}))
    assert tg["running_rms"]["passed"] is None and tg["limits"]["passed"] is True


# ---------------------------------------------------------------------------- --track: any target track
TRACK_CSV = "t,x,y\n1.0,20,-10\n8.0,20,0\n15.0,20,10\n"  # a straight walk 20 m in front, from t = 1 s


def test_a_user_track_runs_end_to_end(tmp_path):
    track = tmp_path / "walk.csv"
    track.write_text(TRACK_CSV)
    out = tmp_path / "out"
    code, res, err = sentry(["--out", str(out), "--track", str(track), "--variants", "walking", "paper_roll",
                             "--controllers", "pid", "computed_torque", "--no-figures", "--mount-height", "3.5",
                             "--fov-deg", "2"])
    assert code == 0, err
    assert METRICS_KEYS <= set(res) and set(res["controllers"]) == {"pid", "computed_torque"}
    assert set(res["variants"]) == {"walking", "paper_roll"}
    assert all(m["status"] == "ok" for v in res["variants"].values() for m in v.values())
    sc = res["scenario"]["walking"]
    assert sc["track"]["name"] == "walk.csv" and sc["track"]["rows"] == 3 and sc["track"]["start_s"] == 1.0
    assert sc["mount_height"] == 3.5 and sc["fov_deg"] == 2.0 and sc["target_height"] == 1.5
    m = res["controllers"]["pid"]
    assert m["duration_s"] == pytest.approx(14.0, abs=1e-3) and m["rms_error_at_turns_mrad"] is None  # no turns
    header, a = load_csv(out / "trajectory_pid.csv")
    assert header == HEADER and a[0, COL["t"]] == 1.0 and a[-1, COL["t"]] == pytest.approx(15.0, abs=1e-3)
    np.testing.assert_allclose(a[:, COL["target_x"]], 20.0)
    # the CSV's pointing error is the angle to the line of sight from P at 3.5 m
    los = pw.line_of_sight(a[:, COL["target_x"]], a[:, COL["target_y"]], mount_height=3.5)
    e = pw.pointing_error(a[:, [COL["roll"], COL["pitch"], COL["yaw"]]], los)
    np.testing.assert_allclose(a[:, COL["pointing_error"]], e, atol=1e-8)
    # default variants on a track: all but those tied to Tab. 2
    opts = scli.SentryOptions(out=str(tmp_path / "x"), track=str(track))
    assert list(scli._scenarios(opts)[0]) == [v for v in scli.VARIANTS if v != "running"]


@pytest.mark.parametrize("text, row", [
    ("t,x,y\n0,1,2\n1,nan,3\n", "row 3"),
    ("t,x,y\n0,1,2\n0,2,3\n", "row 3"),
    ("t,x\n0,1\n1,2\n", "row 1"),
    ("t,x,y\n0,1,2\n", "only one row"),
    ("", "empty file"),
])
def test_a_bad_track_file_exits_2_naming_file_and_row(tmp_path, text, row):
    track = tmp_path / "bad.csv"
    track.write_text(text)
    out = tmp_path / "never"
    code, stdout, err = sentry(["--out", str(out), "--track", str(track), "--controllers", "pid"])
    assert code == 2 and stdout == ""
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    msg = json.loads(lines[0])["error"]
    assert "--track" in msg and str(track) in msg and row in msg
    assert not out.exists()


@pytest.mark.parametrize("argv, option", [
    (["--variants", "running"], "--variants"),
    (["--mount-height", "-1"], "--mount-height"),
    (["--fov-deg", "0"], "--fov-deg"),
    (["--target-height", "1.2"], "--target-height"),  # the track has its own z
    (["--fov-deg", "nan"], "--fov-deg"),
])
def test_bad_track_options_exit_2(tmp_path, argv, option):
    track = tmp_path / "z.csv"
    track.write_text("t,x,y,z\n0,20,-10,1\n10,20,10,1\n")
    code, stdout, err = sentry(["--out", str(tmp_path / "never"), "--track", str(track), "--controllers", "pid",
                                *argv])
    assert code == 2 and stdout == "" and len(err.splitlines()) == 1
    assert option in json.loads(err)["error"]


# ---------------------------------------------------------------------------- the report answers first; --animate
def test_report_summary_first_and_best_marked(walking):
    out, res = walking
    page = (out / "report.html").read_text(encoding="utf-8")
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    assert page.index("id='summary'") < page.index("<h2>Scenario</h2>") < page.index("id='metrics'")
    summary = page[page.index("id='summary'"):page.index("</section>")]
    best = res["targets"]["walking_rms"]["controller"]
    assert f"Best on the walking intruder: <b>{best}</b>" in summary
    assert "The paper's claim (§10):" in summary and "fuzzy PD fastest" in summary  # the three were run
    assert f"<td class=\"l best\">{best}</td>" in page  # the best controller's name marked in the metrics tables
    # the lowest acquisition time is marked, and only it
    acq = {c: m["acquisition_time_s"] for c, m in res["controllers"].items()}
    first = min(acq, key=acq.get)
    assert re.search(rf'<td class="l( best)?">{first}</td><td class="best">{acq[first]:.3f}</td>', page)
    for c in acq:
        if acq[c] > acq[first] + 1e-9:
            assert re.search(rf'<td class="l( best)?">{c}</td><td>{acq[c]:.3f}</td>', page)
    assert "What is modelled and what is not" in page and "backlash" in page and "rigid links" in page
    assert "<div class='tw' id='metrics-pointing'>" in page and "<div class='tw' id='metrics-effort'>" in page


def test_animate_writes_the_gif_into_the_report(tmp_path):
    out_dir = tmp_path / "anim"
    argv = ["sentry", "--out", str(out_dir), "--variants", "running", "--controllers", "pid", "fuzzy_smc",
            "--no-figures", "--animate", "--animate-controller", "fuzzy_smc"]
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        assert main(argv) == 0, err.getvalue()
    text = buf.getvalue()
    from PIL import Image

    gif = out_dir / "animation.gif"
    im = Image.open(gif)
    assert im.format == "GIF" and im.n_frames > 50 and im.info["duration"] == 50  # 20 frames a second
    assert im.size[0] >= 1000  # as wide as the report's body
    assert gif.stat().st_size < 1.5e6
    page = (out_dir / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img[^>]*src="data:image/gif;base64,([^"]+)"', page)
    assert len(srcs) == 1 and base64.b64decode(srcs[0]) == gif.read_bytes()
    assert "fuzzy_smc, running intruder" in page
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["animation"] == {"file": "animation.gif", "variant": "running", "controller": "fuzzy_smc"}
    assert "animation.gif" in metrics["files"]
    assert json.loads((out_dir / "timings.json").read_text())["wall_s"]["animation"] > 0
    # the human output says what each target means, naming a controller only where the target is about one
    assert "target running_rms" not in text and "target limits" not in text
    assert re.search(r"running intruder, best controller's RMS pointing error: (PASS|FAIL), (pid|fuzzy_smc) ", text)
    line = next(ln for ln in text.splitlines() if "limits" in ln and "every run" in ln)
    assert "pid" not in line and "fuzzy_smc" not in line
    assert "walking intruder, best controller's RMS pointing error: not run" in text


@pytest.mark.parametrize("argv, option", [
    (["--animate-controller", "pid"], "--animate-controller"),  # without --animate
    (["--animate", "--animate-controller", "fuzzy_pd"], "--animate-controller"),  # not among the controllers run
    (["--animate", "--animate-controller", "lqr"], "--animate-controller"),
])
def test_animate_options_are_checked(tmp_path, argv, option):
    out = tmp_path / "never"
    code, stdout, err = sentry(["--out", str(out), "--variants", "running", "--controllers", "pid", *argv])
    assert code == 2 and stdout == "" and "Traceback" not in err
    assert option in json.loads(err.splitlines()[0])["error"]
    assert not out.exists()


def test_animate_is_not_for_the_robustness_study(tmp_path):
    code, stdout, err = sentry(["--study", "robustness", "--quick", "--animate", "--out", str(tmp_path / "r")])
    assert code == 2 and "--animate" in json.loads(err.splitlines()[0])["error"]
