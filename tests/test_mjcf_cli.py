"""``parawrist mjcf``: the options of the model (step, camera field) and what the JSON says the model holds."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw
from parawrist.dynamics.mjcf import mjcf_sensor_names
from parawrist.sentry.scenario import sentry_design

ENV = {**os.environ, "PYTHONPATH": os.path.join(os.path.dirname(__file__), os.pardir, "src")}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "parawrist", *map(str, args)], capture_output=True, text=True,
                          env=ENV, timeout=300)


def test_mjcf_options_and_the_model_summary(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    design = sentry_design()  # the hanging mount: gravity +z in the base frame
    dfile = tmp_path / "sentry.json"
    design.to_json(dfile)
    f = tmp_path / "w.xml"
    r = _cli("--json", "mjcf", "--design", dfile, "--out", f, "--check", "--timestep", "5e-4", "--fov-deg", "3")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert f.read_text() == pw.to_mjcf(pw.Design.from_json(dfile), timestep=5e-4, fovy_deg=3.0)
    mod = out["model"]
    assert mod["timestep_s"] == 5e-4 and mod["gravity_m_s2"] == [0.0, 0.0, 9.81] and mod["gravity_frame"] == "base"
    assert mod["sensors"] == mjcf_sensor_names() and mod["camera"]["fovy_deg"] == 3.0
    assert mod["stroke_limits"]["leg_length_m"] == list(design.stroke)
    np.testing.assert_allclose(np.array(mod["stroke_limits"]["slide_range_m"]) + design.home_leg_length,
                               design.stroke, atol=1e-15)
    chk = out["check"]
    assert chk["timestep_s"] == 5e-4 and chk["gravity_m_s2"] == [0.0, 0.0, 9.81]
    assert (chk["nsensor"], chk["ncam"], chk["limited_slides"]) == (14, 1, 3)
    m = mujoco.MjModel.from_xml_path(str(f))
    assert m.cam_fovy[0] == 3.0 and m.opt.timestep == 5e-4
    # the defaults: the simulation's 1 ms step and the sentry camera's 2.2 deg
    g = tmp_path / "d.xml"
    r = _cli("--json", "mjcf", "--out", g)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["model"]["timestep_s"] == 1e-3 and out["model"]["camera"]["fovy_deg"] == pytest.approx(2.2)
    assert out["check"] is None
    assert 'timestep="0.001"' in g.read_text()
    assert not list(tmp_path.glob(".tmp-*"))


@pytest.mark.parametrize("args, flag", [(("--timestep", "0"), "--timestep"), (("--timestep", "2"), "--timestep"),
                                        (("--timestep", "nan"), "--timestep"), (("--fov-deg", "0"), "--fov-deg"),
                                        (("--fov-deg", "180"), "--fov-deg"), (("--fov-deg", "-3"), "--fov-deg")])
def test_mjcf_bad_values_exit_2_with_one_line(tmp_path, args, flag):
    f = tmp_path / "w.xml"
    r = _cli("mjcf", "--out", f, *args)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0] and "Traceback" not in r.stderr
    assert not f.exists() and not list(tmp_path.iterdir())
