"""Design files (docs/conventions.md, "Design files"): round trip, every malformed kind, the CLI's --design FILE."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw
from parawrist.errors import DesignFileError
from parawrist.sentry.scenario import sentry_design

ENV = {**os.environ, "PYTHONPATH": os.path.join(os.path.dirname(__file__), os.pardir, "src")}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "parawrist", *args], capture_output=True, text=True, env=ENV,
                          timeout=300)


@pytest.mark.parametrize("design", [pw.Design.preset(n) for n in pw.Design.preset_names()] + [
    sentry_design(), pw.Design(h=0.23, rb=0.12, rp=0.14, delta=0.1, payload_com=(0.001, -0.002, 0.04),
                               stroke=(0.171, 0.329), name="mine")])
def test_round_trip_is_exact(design, tmp_path):
    text = design.to_json()
    back = pw.Design.from_json(text)
    assert back == design and back.name == design.name
    path = tmp_path / "d.json"
    assert design.to_json(path) == text
    assert path.read_text() == text
    assert pw.Design.from_json(path) == design
    assert pw.Design.from_json(str(path)) == design
    # every field is in the file, in SI units and radians as the dataclass holds them
    obj = json.loads(text)
    assert set(obj) == {f.name for f in __import__("dataclasses").fields(pw.Design)}
    assert obj["beta"] == list(design.beta)


def test_missing_fields_take_defaults(tmp_path):
    d = pw.Design.from_json('{"h": 0.24, "payload_mass": 1.0}')
    assert (d.h, d.payload_mass) == (0.24, 1.0)
    ref = pw.Design.preset("paper-optimized")
    assert (d.rb, d.rp, d.stroke, d.gravity) == (ref.rb, ref.rp, ref.stroke, ref.gravity)
    assert d.name == "custom"
    p = tmp_path / "site_a.json"
    p.write_text("{}")
    assert pw.Design.from_json(p).name == "site_a"  # a file without "name" is named after itself
    assert pw.Design.from_json(p) == ref


@pytest.mark.parametrize(("text", "words"), [
    ("", "not valid JSON"),
    ("{", "not valid JSON"),
    ('{"h": NaN}', "not valid JSON"),
    ('{"h": Infinity}', "not valid JSON"),
    ("[0.25, 0.1, 0.1]", "JSON object"),
    ('{"hh": 0.25}', "unknown key"),
    ('{"h": "0.25"}', "h: expected a number"),
    ('{"h": true}', "h: expected a number"),
    ('{"h": null}', "h: expected a number"),
    ('{"stroke": 0.2}', "stroke: expected an array"),
    ('{"stroke": [0.17]}', "stroke"),
    ('{"gravity": [0, 0, "g"]}', "gravity: expected an array"),
    ('{"name": 3}', "name: expected a string"),
    ('{"h": 1e999}', "h: must be finite"),
    ('{"h": -0.2}', "h"),
    ('{"stroke": [0.33, 0.17]}', "stroke"),
    ('{"beta": [0, 1]}', "beta"),
])
def test_malformed_files_are_refused_by_name(text, words, tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(DesignFileError) as exc:
        pw.Design.from_json(p)
    assert str(p) in str(exc.value) and words in str(exc.value)
    assert isinstance(exc.value, ValueError) and isinstance(exc.value, pw.ParawristError)


def test_unreadable_sources(tmp_path):
    with pytest.raises(DesignFileError, match="cannot read"):
        pw.Design.from_json(tmp_path / "missing.json")
    with pytest.raises(DesignFileError, match="cannot read"):
        pw.Design.from_json(tmp_path)
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(DesignFileError):
        pw.Design.from_json(tmp_path / "bin.json")
    with pytest.raises(TypeError, match="path_or_text"):
        pw.Design.from_json(3)


def test_write_failure_leaves_nothing(tmp_path):
    d = sentry_design()
    target = tmp_path / "no_such_dir" / "d.json"
    with pytest.raises(OSError):
        d.to_json(target)
    assert not target.parent.exists()
    p = tmp_path / "keep.json"
    p.write_text("old")
    os.chmod(tmp_path, 0o500)
    try:
        if os.access(tmp_path, os.W_OK):  # root ignores the mode
            pytest.skip("running as root: the directory stays writable")
        with pytest.raises(OSError):
            d.to_json(p)
        assert p.read_text() == "old"
    finally:
        os.chmod(tmp_path, 0o700)


def test_cli_takes_a_design_file(tmp_path):
    d = pw.Design.preset("paper-initial").replace(gravity=(0.0, 0.0, 9.81), name="eave")
    f = tmp_path / "eave.json"
    d.to_json(f)
    q = [3.0, -4.0, 10.0]
    r = _cli("--json", "ik", "--design", str(f), "--angles-deg", *map(str, q))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["design"] == "eave"
    np.testing.assert_allclose(out["legs"], pw.ik(d, np.radians(q)), rtol=0, atol=1e-15)
    r = _cli("--json", "aim", "--x", "6", "--y", "1", "--design", str(f))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["design"] == "eave"


@pytest.mark.parametrize("content", [None, '{"h": 2}', '{"zz": 1}'])
def test_cli_bad_design_file_exits_2_with_one_line(content, tmp_path):
    f = tmp_path / "d.json"
    if content is not None:
        f.write_text(content)
    r = _cli("--json", "ik", "--design", str(f), "--angles-deg", "0", "0", "0")
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    msg = json.loads(lines[0])["error"]
    assert "--design" in msg and str(f) in msg


def test_cli_unknown_preset_names_the_option():
    r = _cli("ik", "--design", "paper-best", "--angles-deg", "0", "0", "0")
    assert r.returncode == 2 and "--design" in r.stderr and "paper-best" in r.stderr


def test_sentry_flies_a_design_file_and_writes_compact_csvs(tmp_path):
    """optimize -> design.json -> sentry --design: the design reaches the run; CSVs at 100 Hz unless --full-rate."""
    track = tmp_path / "walk.csv"
    track.write_text("t,x,y\n0,12,4\n4,12,-2\n")
    heavy = sentry_design().replace(payload_mass=2.0, name="heavy-camera")
    f = tmp_path / "heavy.json"
    heavy.to_json(f)
    common = ["sentry", "--track", str(track), "--variants", "walking", "--controllers", "pid", "--no-figures"]
    r0 = _cli("--json", *common, "--out", str(tmp_path / "a"))
    r1 = _cli("--json", *common, "--design", str(f), "--out", str(tmp_path / "b"), "--full-rate")
    assert r0.returncode == 0 and r1.returncode == 0, (r0.stderr, r1.stderr)
    m0, m1 = (json.loads(r.stdout)["controllers"]["pid"] for r in (r0, r1))
    assert m0["peak_leg_force_N"] != m1["peak_leg_force_N"]  # a heavier camera needs other forces
    rows0 = (tmp_path / "a" / "trajectory_pid.csv").read_text().splitlines()
    rows1 = (tmp_path / "b" / "trajectory_pid.csv").read_text().splitlines()
    assert len(rows1) - 1 == 4001 and len(rows0) - 1 == 401  # 1 kHz, or one row every 10 ms
    t0 = np.array([float(x.split(",")[0]) for x in rows0[1:]])
    np.testing.assert_allclose(np.diff(t0), 0.01, atol=1e-9)
    bad = _cli("--json", *common, "--design", str(tmp_path / "nope.json"), "--out", str(tmp_path / "c"))
    assert bad.returncode == 2 and "--design" in json.loads(bad.stderr)["error"]
    assert not (tmp_path / "c").exists()
