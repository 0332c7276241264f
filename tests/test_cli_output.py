"""The command line's outputs under failure (issue 9, items 10 and 11), in real subprocesses.

* ``--out DIR`` holds one complete run at any instant: SIGKILL at seeded random instants (most
  of them inside the few tenths of a second where the files are written and swapped in) leaves
  ``DIR`` byte for byte the previous run or the new one; the staging a killed run leaves is
  removed by the next run, and staging in use is never touched.
* identical runs write identical bytes (wall times only in ``timings.json``, names relative).
* a write error on stdout, a full disk (a small tmpfs; skipped where mounting is impossible),
  a closed pipe and Ctrl-C end with their exit statuses (74, 74, 141, 130), one line on stderr
  (none for the pipe), and ``DIR`` as it was.

The runs are the cheapest sentry study (``--variants running --controllers pid --no-figures``,
about 2 s) and a 10 deg workspace map.
"""

import contextlib
import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import parawrist
from parawrist import _io
from parawrist.cli import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_IO

SRC = os.path.dirname(os.path.dirname(os.path.abspath(parawrist.__file__)))
SENTRY = ["sentry", "--variants", "running", "--controllers", "pid", "--no-figures"]
SENTRY_FILES = ["metrics.json", "report.html", "timings.json", "trajectory_running_pid.csv"]
#: Seed of the kill instants.
SEED = 20261215


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _argv(*args):
    return [sys.executable, "-m", "parawrist", *args]


def _sigint_default():
    # a child of a non-interactive shell may inherit SIGINT ignored; Python then never raises KeyboardInterrupt
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(*args, **kw):
    """Run ``parawrist ARGS`` to completion; return the CompletedProcess (text)."""
    kw.setdefault("capture_output", True)
    return subprocess.run(_argv(*args), env=_env(), text=True, timeout=120, **kw)


def snapshot(d):
    """{name: bytes} of the files of ``d`` (None if ``d`` is missing); ``timings.json`` only checked to parse."""
    if not os.path.exists(d):
        return None
    out = {}
    for n in sorted(os.listdir(d)):
        with open(os.path.join(d, n), "rb") as fh:
            data = fh.read()
        if n == "timings.json":
            assert "wall_s" in json.loads(data) or "elapsed_s" in json.loads(data)
            data = b""
        out[n] = data
    return out


def consistent(d):
    """``d`` holds one complete run: its metrics.json lists exactly the files present."""
    with open(os.path.join(d, "metrics.json"), encoding="utf-8") as fh:
        listed = json.load(fh)["files"]
    return sorted(listed) == sorted(os.listdir(d)) and listed[-1] == "metrics.json"


def fake_old_run(d):
    """A small complete previous run in ``d`` (what a run with another controller would leave)."""
    os.makedirs(d)
    files = ["trajectory_running_fuzzy_smc.csv", "report.html", "timings.json", "metrics.json"]
    with open(os.path.join(d, files[0]), "w") as fh:
        fh.write("t,roll\n0,0\n")
    with open(os.path.join(d, files[1]), "w") as fh:
        fh.write("<html></html>\n")
    with open(os.path.join(d, files[2]), "w") as fh:
        fh.write('{"wall_s": {}}\n')
    with open(os.path.join(d, files[3]), "w") as fh:
        json.dump({"controllers": {"fuzzy_smc": {}}, "files": files}, fh)
    return snapshot(d)


def staging(parent):
    return sorted(n for n in os.listdir(parent) if _io.STAGE_TAG in n)


def _stage_dirs(parent):
    """The staging directories under ``parent``: ``.DIR.parawrist-*`` (and, of older versions, ``DIR/.sentry-*``)."""
    for e in os.scandir(parent):
        if e.is_dir(follow_symlinks=False):
            if _io.STAGE_TAG in e.name:
                yield e.path
            else:
                with contextlib.suppress(FileNotFoundError):
                    yield from (s.path for s in os.scandir(e.path) if s.name.startswith(".sentry-"))


def _writing(parent):
    """Whether a run has started writing a file into its staging directory under ``parent``."""
    for d in _stage_dirs(parent):
        with contextlib.suppress(FileNotFoundError):
            if os.listdir(d):
                return True
    return False


def launch(args, parent, **kw):
    """Start ``parawrist ARGS``; return (process, start time)."""
    p = subprocess.Popen(_argv(*args), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_sigint_default, **kw)
    return p, time.monotonic()


def wait_writing(p, parent, timeout=60.0):
    """Poll until the run writes its first file (or ends); return the time it did, or None if it ended."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if p.poll() is not None:
            return None
        if _writing(parent):
            return time.monotonic()
        time.sleep(0.001)
    raise AssertionError("the run never started writing")


# ---------------------------------------------------------------------------- the output directory
def test_sigkill_at_random_instants_never_leaves_a_mix(tmp_path):
    ref_dir = tmp_path / "ref"
    ref_dir.mkdir()
    p, t0 = launch([*SENTRY, "--out", str(ref_dir / "out")], str(ref_dir))
    t_write = wait_writing(p, str(ref_dir))
    out_s, err_s = p.communicate(timeout=120)
    t_exit = time.monotonic()
    assert p.returncode == 0, err_s
    new = snapshot(ref_dir / "out")
    assert sorted(new) == SENTRY_FILES and consistent(ref_dir / "out")
    write_s = t_exit - t_write  # writing, the swap and the interpreter's exit
    start_s = t_write - t0

    parent = tmp_path / "runs"
    parent.mkdir()
    d = parent / "out"
    rng = np.random.default_rng(SEED)
    outcomes = []
    for i in range(8):
        if d.exists():
            shutil.rmtree(d)
        old = fake_old_run(d)
        p, t0 = launch([*SENTRY, "--out", str(d)], str(parent))
        if i < 2:  # anywhere in the run
            time.sleep(rng.uniform(0.0, start_s + write_s))
        else:  # in the writing and the swap
            wait_writing(p, str(parent))
            time.sleep(rng.uniform(0.0, write_s))
        p.kill()
        p.communicate(timeout=60)
        now = snapshot(d)
        assert now in (old, new), (i, sorted(now or {}))  # never a mix of the two runs
        assert consistent(d)
        outcomes.append("new" if now == new else "old")
    print("SIGKILL outcomes:", outcomes)
    # the staging of the killed runs is removed by the next run; the next run completes
    r = cli(*SENTRY, "--out", str(d))
    assert r.returncode == 0, r.stderr
    assert snapshot(d) == new and os.listdir(parent) == ["out"]
    assert "old" in outcomes  # the kills did land before the swap (and the test saw them)


def test_staging_in_use_is_kept_and_leftovers_removed(tmp_path):
    parent = str(tmp_path)
    prefix = f".out{_io.STAGE_TAG}"
    # a live run's staging: locked by another process
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, os, sys, time\n"
        f"held = os.path.join({parent!r}, {prefix!r} + str(os.getpid()) + '-held')\n"
        "os.mkdir(held); fd = os.open(held, os.O_RDONLY)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX); print(held, flush=True); time.sleep(60)\n")],
        stdout=subprocess.PIPE, text=True)
    try:
        held = holder.stdout.readline().strip()
        assert os.path.isdir(held)
        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True).stdout.strip()
        stale = os.path.join(parent, f"{prefix}{dead}-abc")  # its pid has ended
        os.makedirs(os.path.join(stale, "sub"))
        young = os.path.join(parent, f"{prefix}{os.getpid()}-new")  # a live pid, not locked yet, young
        os.mkdir(young)
        aged = os.path.join(parent, f"{prefix}{os.getpid()}-aged")  # a live (reused) pid, unlocked for long
        os.mkdir(aged)
        past = time.time() - 2 * _io.STALE_AFTER_S
        os.utime(aged, (past, past))
        other = os.path.join(parent, f".other{_io.STAGE_TAG}{dead}-abc")  # another DIR's
        os.mkdir(other)
        removed = _io.remove_stale_staging(parent, prefix)
        assert sorted(removed) == sorted([stale, aged])
        assert sorted(os.listdir(parent)) == sorted(os.path.basename(p) for p in (held, young, other))
    finally:
        holder.kill()
        holder.wait()
    assert _io.remove_stale_staging(parent, prefix) == [held]  # its owner is gone


def test_identical_runs_write_identical_bytes(tmp_path):
    for d in ("a", "b"):
        r = cli(*SENTRY, "--out", str(tmp_path / d), "--json")
        assert r.returncode == 0, r.stderr
        res = json.loads(r.stdout)
        assert res["files"] == [str(tmp_path / d / n) for n in
                                ("trajectory_running_pid.csv", "report.html", "timings.json", "metrics.json")]
        assert "wall_s" in res
    a, b = snapshot(tmp_path / "a"), snapshot(tmp_path / "b")
    assert a == b and sorted(a) == SENTRY_FILES
    saved = json.loads(a["metrics.json"])
    assert "wall_s" not in saved and saved["files"] == ["trajectory_running_pid.csv", "report.html", "timings.json",
                                                        "metrics.json"]
    with open(tmp_path / "a" / "timings.json", encoding="utf-8") as fh:
        assert set(json.load(fh)["wall_s"]) == {"runs", "reference", "study", "outputs", "total"}


def test_workspace_runs_are_identical_and_replace_the_directory(tmp_path):
    d = tmp_path / "ws"
    fake_old_run(d)
    args = ["workspace", "--step-deg", "10", "--svg", "--out", str(d)]
    first = cli(*args)
    assert first.returncode == 0, first.stderr
    one = snapshot(d)  # the previous run's files are gone
    assert sorted(one) == ["metrics.json", "pointing.png", "pointing.svg", "workspace_3d.png", "workspace_3d.svg"]
    assert json.loads(one["metrics.json"])["files"] == ["workspace_3d.png", "workspace_3d.svg", "pointing.png",
                                                        "pointing.svg", "metrics.json"]
    again = cli(*args)
    assert again.returncode == 0 and snapshot(d) == one  # byte-identical, SVG included
    assert os.listdir(tmp_path) == ["ws"]


# ---------------------------------------------------------------------------- CLI output failures
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize("json_flag", [False, True])
def test_stdout_write_error_exits_74_with_one_line(json_flag):
    with open("/dev/full", "w") as full:
        r = cli(*(["--json"] if json_flag else []), "ik", "--angles-deg", "1", "2", "3", stdout=full,
                stderr=subprocess.PIPE, capture_output=False)
    assert r.returncode == EXIT_IO == 74
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    if json_flag:
        assert json.loads(lines[0]) == {"error": "parawrist ik: stdout: No space left on device"}
    else:
        assert lines[0] == "parawrist ik: error: stdout: No space left on device"


def test_closed_pipe_ends_quietly():
    r, w = os.pipe()
    os.close(r)  # the reader is gone before anything is written
    try:
        p = subprocess.run(_argv("--json", "demo"), env=_env(), stdout=w, stderr=subprocess.PIPE, text=True,
                           timeout=120)
    finally:
        os.close(w)
    assert p.returncode == EXIT_BROKEN_PIPE == 141 and p.stderr == ""


def test_head_ends_quietly():
    cmd = f"{sys.executable} -m parawrist --json demo | head -c 10"
    p = subprocess.run(["bash", "-c", cmd], env=_env(), capture_output=True, timeout=120)
    assert p.returncode == 0 and len(p.stdout) == 10 and p.stderr == b""


@pytest.mark.parametrize("when", ["study", "writing"])
def test_ctrl_c_exits_130_and_leaves_nothing_half_made(tmp_path, when):
    d = tmp_path / "out"
    old = fake_old_run(d)
    p, _ = launch([*SENTRY, "--out", str(d)], str(tmp_path))
    if when == "study":
        t_end = time.monotonic() + 60
        while not staging(tmp_path) and p.poll() is None and time.monotonic() < t_end:
            time.sleep(0.002)
        time.sleep(0.05)
    else:
        assert wait_writing(p, str(tmp_path)) is not None
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == EXIT_INTERRUPTED == 130
    assert out == "" and err.splitlines() == ["parawrist sentry: error: interrupted"]
    assert snapshot(d) == old and os.listdir(tmp_path) == ["out"]  # DIR untouched, staging removed


@pytest.mark.parametrize("args, first", [
    (SENTRY, "trajectory_running_pid.csv"),
    (["workspace", "--step-deg", "10"], "workspace_3d.png"),
])
def test_full_disk_exits_74_naming_the_file(small_disk, args, first):
    d = small_disk / "out"
    old = fake_old_run(d)
    r = cli(*args, "--out", str(d))
    assert r.returncode == EXIT_IO == 74
    lines = r.stderr.splitlines()
    assert lines == [f"parawrist {args[0]}: error: {d / first}: No space left on device"], r.stderr
    assert snapshot(d) == old and os.listdir(small_disk) == ["out"]  # DIR as it was, no staging left


def test_output_error_names_the_final_path(tmp_path):
    # in-process: a write failure inside the staging directory is reported under DIR's name
    od = _io.OutputDir(tmp_path / "out")
    exc = OSError(errno.ENOSPC, "No space left on device", os.path.join(od.stage, "a.csv"))
    named = od.named(exc)
    assert isinstance(named, _io.OutputError) and named.filename == str(tmp_path / "out" / "a.csv")
    od.discard()
    assert os.listdir(tmp_path) == []
    with pytest.raises(ValueError, match="--out"):
        _io.OutputDir(None)


# ---------------------------------------------------------------------------- the commit, step by step
_COMMIT_SCRIPT = r'''
import importlib.util, os, shutil, signal, sys
spec = importlib.util.spec_from_file_location("pw_io", sys.argv[1])
io = importlib.util.module_from_spec(spec); spec.loader.exec_module(io)
K, exchange_works, d = int(sys.argv[2]), sys.argv[3] == "1", sys.argv[4]
n = [0]
def killing(f):
    def g(*a, **k):
        n[0] += 1
        if n[0] == K:
            os.kill(os.getpid(), signal.SIGKILL)
        return f(*a, **k)
    return g
os.replace, os.rename, shutil.rmtree = killing(os.replace), killing(os.rename), killing(shutil.rmtree)
io.exchange = killing(io.exchange if exchange_works else (lambda a, b: False))
with io.OutputDir(d) as out:
    for name in ("a.csv", "b.html", "metrics.json"):
        io.atomic_write_text(os.path.join(out.stage, name), "NEW " + name + "\n")
'''


@pytest.mark.parametrize("exchange_works", [True, False])
def test_sigkill_at_every_step_of_the_commit(tmp_path, exchange_works):
    # every rename-like call of a run (the atomic writes into the staging directory, the swap, the
    # removal of the old run): SIGKILL just before it leaves the old run or the new one, never a mix
    # the user's notes.txt beside the old run is in both (kept, issue 19); trajectory_x.csv is the old run's
    new = {n: ("NEW " + n + "\n").encode() for n in ("a.csv", "b.html", "metrics.json")} | {"notes.txt": b"MINE\n"}
    outcomes = []
    for k in range(1, 9):
        parent = tmp_path / f"k{k}"
        d = parent / "out"
        d.mkdir(parents=True)
        old = {"metrics.json": b"OLD\n", "trajectory_x.csv": b"OLD\n", "notes.txt": b"MINE\n"}
        for n, b in old.items():
            (d / n).write_bytes(b)
        r = subprocess.run([sys.executable, "-c", _COMMIT_SCRIPT, _io.__file__, str(k), "1" if exchange_works else "0",
                            str(d)], capture_output=True, text=True, timeout=60)
        now = {n: (d / n).read_bytes() for n in os.listdir(d)} if d.exists() else None
        if exchange_works:
            assert now in (old, new), (k, now)
        else:  # two renames: between them DIR is missing, the old run complete under the -old name
            assert now in (old, new, None), (k, now)
        outcomes.append("done" if r.returncode == 0 else ("new" if now == new else "old" if now == old else "none"))
        if now is None:  # the next run puts the old run back first
            _io.remove_stale_staging(str(parent), f".out{_io.STAGE_TAG}", restore_to=str(d))
            assert {n: (d / n).read_bytes() for n in os.listdir(d)} == old
        if r.returncode == 0:
            assert os.listdir(parent) == ["out"]
            break
        # the next run removes what the killed one left next to DIR
        assert _io.remove_stale_staging(str(parent), f".out{_io.STAGE_TAG}") or not staging(parent)
        assert not staging(parent)
    assert "old" in outcomes and "new" in outcomes and outcomes[-1] == "done", outcomes
    assert ("none" in outcomes) is not exchange_works, outcomes


def test_write_error_in_process_exits_74_naming_the_file(tmp_path, monkeypatch, capsys):
    # the same path as a full disk, where no tmpfs can be mounted: every write into DIR fails with ENOSPC
    from parawrist.cli import main

    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, name):
            return getattr(self.fh, name)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

    monkeypatch.setattr(os, "fdopen", lambda *a, **k: Full(real_fdopen(*a, **k)))
    d = tmp_path / "out"
    old = fake_old_run(d)
    code = main([*SENTRY, "--out", str(d), "--json"])
    out, err = capsys.readouterr()
    assert code == 74 and out == ""
    assert err.splitlines() == [json.dumps(
        {"error": f"parawrist sentry: {d / 'trajectory_running_pid.csv'}: No space left on device"})]
    assert snapshot(d) == old and os.listdir(tmp_path) == ["out"]
