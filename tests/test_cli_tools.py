"""The device commands (feasible, fk-track, mjcf) and the feasibility word of ik."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw

ENV = {**os.environ, "PYTHONPATH": os.path.join(os.path.dirname(__file__), os.pardir, "src")}
D = pw.Design.preset("paper-optimized")


def _cli(*args):
    r = subprocess.run([sys.executable, "-m", "parawrist", *map(str, args)], capture_output=True, text=True, env=ENV,
                       timeout=300)
    return r


def _json(*args):
    r = _cli("--json", *args)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _error(*args):
    r = _cli("--json", *args)
    assert r.returncode == 2 and r.stdout == "", (r.returncode, r.stdout)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])["error"]


@pytest.mark.parametrize("q_deg", [(5.0, 10.0, 20.0), (0.0, 0.0, 180.0), (0.0, 80.0, 0.0), (40.0, -30.0, 60.0)])
def test_feasible_agrees_with_the_library(q_deg):
    out = _json("feasible", "--angles-deg", *q_deg)
    q = np.radians(q_deg)
    f = pw.feasible(D, q)
    assert (out["ok"], out["stroke"], out["joint_angle"], out["collision"]) == (
        bool(f.ok), bool(f.stroke), bool(f.joint_angle), bool(f.collision))
    legs = pw.ik(D, q)
    np.testing.assert_allclose(out["legs"], legs, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out["stroke_margin_m"], np.minimum(legs - D.stroke[0], D.stroke[1] - legs), atol=1e-15)
    assert out["clearance_m"] == pytest.approx(float(f.clearance), abs=1e-15)
    assert set(out["failing"]) == {k for k in ("stroke", "joint_angle", "collision") if not out[k]}
    assert (min(out["stroke_margin_m"]) >= 0) == out["stroke"]


def test_feasible_margin_shrinks_the_stroke():
    # a pose whose shortest leg margin is 1 mm: feasible, but not with the safe set's 2 mm
    from scipy.optimize import brentq

    def margin(p):
        legs = pw.ik(D, np.array([0.0, p, 0.0]))
        return float(np.minimum(legs - D.stroke[0], D.stroke[1] - legs).min()) - 1e-3

    p = brentq(margin, 0.0, 1.2)
    q_deg = (0.0, float(np.degrees(p)), 0.0)
    assert _json("feasible", "--angles-deg", *q_deg)["stroke"]
    out = _json("feasible", "--angles-deg", *q_deg, "--margin-mm", 2)
    assert not out["stroke"] and not out["ok"] and "stroke" in out["failing"]
    assert "--margin-mm" in _error("feasible", "--angles-deg", 0, 0, 0, "--margin-mm", 200)


def test_ik_says_when_a_pose_is_not_feasible():
    out = _json("ik", "--angles-deg", 0, 0, 180)
    assert not out["feasible"] and not out["within_stroke"] and "stroke" in out["failing"]
    assert max(out["legs"]) > D.stroke[1]
    r = _cli("ik", "--angles-deg", 0, 0, 180)
    assert r.returncode == 0 and "not a feasible pose" in r.stdout
    ok = _json("ik", "--angles-deg", 1, 2, 3)
    assert ok["feasible"] and ok["failing"] == []


def _legs_csv(path, t, legs, header="t,d1,d2,d3"):
    rows = np.column_stack([t, legs]) if header.startswith("t") else legs
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.17g")


def test_fk_track_follows_a_recording(tmp_path):
    t = np.arange(0.0, 1.5, 1e-3)
    q = np.stack([0.1 + 0.1 * np.sin(3 * t), 0.2 * np.sin(2 * t), 0.3 + 0.5 * np.sin(t)], axis=1)
    f = tmp_path / "legs.csv"
    _legs_csv(f, t, pw.ik(D, q))
    out_csv = tmp_path / "track.csv"
    out = _json("fk-track", "--legs-csv", f, "--guess-deg", *np.degrees(q[0]), "--out", out_csv)
    assert out["samples"] == t.size and out["converged"] and out["ambiguous_steps"] == 0
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 0], t, rtol=0, atol=0)
    np.testing.assert_allclose(data[:, 1:4], q, atol=1e-10)
    assert open(out_csv).readline().strip() == "t,roll,pitch,yaw,converged,ambiguous"
    # without t, from a rough guess
    g = tmp_path / "legs_not.csv"
    _legs_csv(g, None, pw.ik(D, q), header="d1,d2,d3")
    out = _json("fk-track", "--legs-csv", g, "--guess-deg", *(np.degrees(q[0]) + 2.0))
    np.testing.assert_allclose(out["end_deg"], np.degrees(q[-1]), atol=1e-8)


@pytest.mark.parametrize(("text", "words"), [
    ("", "empty"),
    ("a,b,c\n0.2,0.2,0.2\n", "row 1"),
    ("d1,d2,d3\n", "no rows"),
    ("d1,d2,d3\n0.25,0.25\n", "row 2"),
    ("d1,d2,d3\n0.25,0.25,x\n", "row 2"),
    ("t,d1,d2,d3\n0,0.25,0.25,0.25\n0,0.25,0.25,0.25\n", "row 3"),
    ("t,d1,d2,d3\n0,0.25,0.25,inf\n", "finite"),
])
def test_fk_track_refuses_bad_files(text, words, tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    out = tmp_path / "o.csv"
    msg = _error("fk-track", "--legs-csv", f, "--out", out)
    assert "--legs-csv" in msg and words in msg
    assert not out.exists()
    assert "--legs-csv" in _error("fk-track", "--legs-csv", tmp_path / "missing.csv")


def test_mjcf_writes_a_loadable_model(tmp_path):
    f = tmp_path / "wrist.xml"
    out = _json("mjcf", "--out", f, "--check")
    assert f.read_text() == pw.to_mjcf(D)
    assert out["check"]["nu"] == 3 and out["files"] == [str(f)]
    # a design file, without the check
    dfile = tmp_path / "d.json"
    pw.Design.preset("paper-initial").to_json(dfile)
    out = _json("mjcf", "--design", dfile, "--out", tmp_path / "w2.xml")
    assert out["check"] is None and (tmp_path / "w2.xml").read_text() == pw.to_mjcf(pw.Design.preset("paper-initial"))
    assert not list(tmp_path.glob(".tmp-*"))
