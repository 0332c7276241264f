"""``--out DIR`` never deletes a file the user brought (issue 19, first item).

* an ``--out`` that holds (at any depth) an input file of the run -- ``--design FILE``, ``--track FILE`` --
  is refused before any work: exit 2, one line naming the input and the option, ``DIR`` untouched;
* replacing a previous run's directory replaces only the files a run writes (``parawrist._io._RUN_ENTRY``);
  every other entry (a ``notes.txt``, a folder of the user's) is kept, byte for byte and as the same file.

The runs are the cheapest ones: a 15 deg workspace map and a sentry run of one variant, one controller,
no figures (a 2 s track for the track case).
"""

import os
import subprocess
import sys

import pytest

import parawrist
from parawrist import _io
from parawrist.design import Design

SRC = os.path.dirname(os.path.dirname(os.path.abspath(parawrist.__file__)))
WORKSPACE = ["workspace", "--step-deg", "15"]
SENTRY = ["sentry", "--variants", "running", "--controllers", "pid", "--no-figures"]
TRACK_CSV = "t,x,y\n0.0,20,-1\n2.0,20,1\n"  # a 2 s walk 20 m in front


def cli(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "parawrist", *args], env=env, capture_output=True, text=True,
                          timeout=300)


def snapshot(d):
    """{relative path: bytes} of every file under ``d``."""
    out = {}
    for root, _, files in os.walk(d):
        for n in files:
            p = os.path.join(root, n)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, d)] = fh.read()
    return out


def an_optimize_folder(d):
    """What ``cp -r opt_ga mine`` gives: an optimize run's files, and a notes.txt of the user's."""
    d.mkdir()
    Design.preset("paper-optimized").to_json(d / "design.json")
    (d / "result.json").write_text('{"method": "ga"}\n')
    (d / "convergence.png").write_bytes(b"\x89PNG not really")
    (d / "notes.txt").write_text("my notes\n")
    return snapshot(d)


def refused(r, d, before, option, input_path):
    assert r.returncode == 2, r.stderr
    assert r.stdout == "" and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "--out" in r.stderr and option in r.stderr and str(input_path) in r.stderr, r.stderr
    assert snapshot(d) == before  # nothing deleted, nothing written
    assert not [n for n in os.listdir(d.parent) if _io.STAGE_TAG in n]  # no staging left


def test_workspace_design_inside_out_is_refused(tmp_path):
    d = tmp_path / "mine"
    before = an_optimize_folder(d)
    r = cli(*WORKSPACE, "--design", str(d / "design.json"), "--out", str(d))
    refused(r, d, before, "--design", d / "design.json")


def test_sentry_design_inside_out_is_refused(tmp_path):
    d = tmp_path / "D"
    before = an_optimize_folder(d)
    r = cli(*SENTRY, "--design", str(d / "design.json"), "--out", str(d))
    refused(r, d, before, "--design", d / "design.json")


def test_sentry_track_inside_out_is_refused(tmp_path):
    d = tmp_path / "D"
    (d / "tracks").mkdir(parents=True)
    (d / "tracks" / "walk.csv").write_text(TRACK_CSV)  # at any depth
    (d / "metrics.json").write_text("{}")  # a previous run's
    before = snapshot(d)
    r = cli("sentry", "--track", str(d / "tracks" / "walk.csv"), "--controllers", "pid", "--no-figures",
            "--out", str(d))
    refused(r, d, before, "--track", d / "tracks" / "walk.csv")


def test_a_relative_input_inside_a_symlinked_out_is_refused(tmp_path):
    d = tmp_path / "mine"
    before = an_optimize_folder(d)
    (tmp_path / "link").symlink_to(d)
    r = subprocess.run([sys.executable, "-m", "parawrist", *WORKSPACE, "--design", "mine/design.json",
                        "--out", "link"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")})
    refused(r, d, before, "--design", "mine/design.json")


def test_users_files_beside_a_previous_run_survive_a_rerun(tmp_path):
    d = tmp_path / "ws"
    first = cli(*WORKSPACE, "--out", str(d))
    assert first.returncode == 0, first.stderr
    (d / "notes.txt").write_text("keep me\n")
    (d / "mine").mkdir()
    (d / "mine" / "data.csv").write_text("a,b\n1,2\n")
    ino = os.stat(d / "notes.txt").st_ino
    old_metrics = os.stat(d / "metrics.json").st_ino
    again = cli(*WORKSPACE, "--out", str(d))
    assert again.returncode == 0, again.stderr
    assert (d / "notes.txt").read_text() == "keep me\n" and os.stat(d / "notes.txt").st_ino == ino  # the same file
    assert (d / "mine" / "data.csv").read_text() == "a,b\n1,2\n"
    assert os.stat(d / "metrics.json").st_ino != old_metrics  # the run's own files were replaced
    assert os.listdir(tmp_path) == ["ws"]  # no staging left


def test_an_input_outside_out_with_a_users_file_inside(tmp_path):
    # the design beside --out (not in it) is fine; the sentry run keeps the user's notes in DIR
    design = tmp_path / "design.json"
    Design.preset("paper-optimized").to_json(design)
    d = tmp_path / "D"
    d.mkdir()
    (d / "metrics.json").write_text("{}")
    (d / "report.html").write_text("<html>old</html>")
    (d / "notes.txt").write_text("mine\n")
    r = cli(*SENTRY, "--design", str(design), "--out", str(d))
    assert r.returncode == 0, r.stderr
    assert (d / "notes.txt").read_text() == "mine\n"
    assert (d / "report.html").read_text() != "<html>old</html>"
    assert sorted(os.listdir(tmp_path)) == ["D", "design.json"]


def test_an_old_style_folder_loses_only_the_runs_names(tmp_path):
    # no record of what the run wrote: only the names a run writes are its own, anything else is kept
    d = tmp_path / "out"
    d.mkdir()
    for n in ("metrics.json", "timings.json", "trajectory_running_fuzzy_smc.csv", "fig6_pid.png"):
        (d / n).write_text("old")
    (d / "notes.txt").write_text("mine")
    (d / "metrics.json.bak").write_text("my copy")
    with _io.OutputDir(d) as od:
        with open(os.path.join(od.stage, "metrics.json"), "w") as fh:
            fh.write("new")
    assert sorted(os.listdir(d)) == ["metrics.json", "metrics.json.bak", "notes.txt"]
    assert (d / "metrics.json").read_text() == "new" and (d / "notes.txt").read_text() == "mine"
    assert od.kept == ["metrics.json.bak", "notes.txt"]
    assert os.listdir(tmp_path) == ["out"]


def test_a_users_file_where_the_run_writes_is_refused(tmp_path):
    # a name the run writes that the user made a directory of: the commit is refused, DIR as it was
    d = tmp_path / "out"
    d.mkdir()
    (d / "metrics.json").write_text("old")
    (d / "notes").mkdir()
    (d / "notes" / "a.txt").write_text("mine")
    od = _io.OutputDir(d)
    os.mkdir(os.path.join(od.stage, "notes"))
    with pytest.raises(ValueError, match="--out: .*'notes'"):
        od.commit()
    assert snapshot(d) == {"metrics.json": b"old", os.path.join("notes", "a.txt"): b"mine"}
    assert os.listdir(tmp_path) == ["out"]


def test_an_input_inside_the_directory_is_refused_in_python(tmp_path):
    d = tmp_path / "out"
    (d / "sub").mkdir(parents=True)
    (d / "sub" / "track.csv").write_text(TRACK_CSV)
    with pytest.raises(ValueError, match=r"--out: .*track\.csv.*--track"):
        _io.OutputDir(d, inputs={str(d / "sub" / "track.csv"): "--track"})
    assert os.listdir(tmp_path) == ["out"]
    _io.OutputDir(d / "sub2", inputs={str(d / "sub" / "track.csv"): "--track"}).discard()  # a sibling is fine
