"""Reliability of the inputs and outputs of every command (issue 17): design files, Ctrl-C while the
command starts, ``--out`` directories.

* A malformed design file -- nested 100,000 deep, a 400- or 5000-digit integer, ``NaN``, a key given
  twice, not an object, not UTF-8, larger than 1 MiB -- is a :class:`DesignFileError` naming the file
  and what is wrong (never a ``RecursionError`` / ``OverflowError``), and ``--design FILE`` exits 2 with
  one line naming ``--design``; a byte-order mark is accepted (as in track files).
* Ctrl-C at any instant of the command's start (the imports of numba, NumPy, SciPy) exits 130 with
  one line, no traceback: timed in real processes, and at chosen imports by a hook.
* Every command's own output is recognised as a previous run (``sentry --study robustness --out D``
  twice); an ``--out`` that cannot be made because of the path (``/proc/x``, a parent that is a file,
  a read-only file system, no permission, a name too long) exits 2 with one line before any work, and
  a full disk still exits 74.
"""

from __future__ import annotations

import ast
import errno
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile
import time

import pytest

import parawrist as pw
from parawrist import _io
from parawrist.cli import main
from parawrist.design import MAX_DESIGN_FILE_BYTES, MAX_DESIGN_NESTING
from parawrist.errors import DesignFileError

SRC = pathlib.Path(pw.__file__).resolve().parents[1]
PKG = SRC / "parawrist"
#: The longest message a refusal may print: one readable line, never a quoted megabyte.
MAX_MESSAGE = 600


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _sigint_default() -> None:
    # a child of a non-interactive shell may inherit SIGINT ignored; Python then never raises KeyboardInterrupt
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "parawrist", *args], capture_output=True, text=True, env=_env(),
                          timeout=timeout)


def _one_error_line(r: subprocess.CompletedProcess, as_json: bool = False) -> str:
    assert r.stdout == "", r.stdout
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    return json.loads(lines[0])["error"] if as_json else lines[0]


# ---------------------------------------------------------------------------- design files
def _deep(n: int) -> str:
    return "[" * n + "]" * n


#: (file content, words the message must hold): each refused with a DesignFileError naming the file.
BAD_FILES = [
    (b'{"h": ' + _deep(100_000).encode() + b"}", f"nested more than {MAX_DESIGN_NESTING} levels"),
    (_deep(100_000).encode(), f"nested more than {MAX_DESIGN_NESTING} levels"),
    (b'{"stroke": ' + b"{" * 50_000 + b"}" * 50_000 + b"}", "nested more than"),
    (b'{"h": 1' + b"0" * 400 + b"}", "h: must be finite"),
    (b'{"h": -1' + b"0" * 400 + b"}", "h: must be finite"),
    (b'{"h": 1' + b"0" * 5000 + b"}", "beyond the range of a float"),  # past int()'s 4300-digit limit
    (b'{"stroke": [0.17, 1' + b"0" * 400 + b"]}", "stroke: must be finite"),
    (b'{"h": 1e400}', "h: must be finite"),
    (b'{"h": NaN}', "h: NaN is not valid JSON"),
    (b'{"gravity": [0, 0, -Infinity]}', "gravity: -Infinity is not valid JSON"),
    (b'{"name": NaN}', "name: expected a string"),
    (b"[0.25, 0.1, 0.1]", "got an array"),
    (b"0.25", "got a number"),
    (b'"h"', "got a string"),
    (b"null", "got null"),
    (b"NaN", "got a number"),
    (b'{"h": 0.25, "h": 0.3}', "key 'h' appears more than once"),
    (b'{"h": 0.25, "stroke": [0.17, 0.33], "stroke": [0.17, 0.33]}', "key 'stroke' appears more than once"),
    (b'{"name": "caf\xe9"}', "not UTF-8 text (byte 0xe9 at offset 13)"),
    (b'\xef\xbb\xbf{"name": "caf\xe9"}', "not UTF-8 text (byte 0xe9 at offset 16)"),
    ('{"h": 0.25}'.encode("utf-16"), "not UTF-8 text"),
    (b'{"h": 0.25' + b" " * MAX_DESIGN_FILE_BYTES + b"}", f"larger than {MAX_DESIGN_FILE_BYTES} bytes"),
    (b'{"h": "' + b"x" * 100_000 + b'"}', "h: expected a number"),
    (b'{"' + b"k" * 100_000 + b'": 1}', "unknown key"),
    (b'{"h": ' + _deep(20).encode() + b"}", "h: expected a number"),
]


@pytest.mark.parametrize(("content", "words"), BAD_FILES, ids=[w[:30] for _, w in BAD_FILES])
def test_a_bad_design_file_is_refused_by_name(content, words, tmp_path):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(DesignFileError) as exc:
        pw.Design.from_json(p)
    msg = str(exc.value)
    assert msg.startswith(f"design file {str(p)!r}: ") and words in msg, msg
    assert len(msg) < MAX_MESSAGE and "\n" not in msg  # a readable line, not the file's value
    assert isinstance(exc.value, ValueError) and exc.value.__cause__ is None


@pytest.mark.parametrize("text", [
    '{"h": ' + _deep(100_000) + "}",
    '{"h": 1' + "0" * 400 + "}",
    '{"h": 1' + "0" * 5000 + "}",
    '{"h": 0.25, "h": 0.3}',
    "[" + "0.1, " * 300_000 + "0.1]",  # longer than the cap
])
def test_bad_design_text_is_refused(text):
    with pytest.raises(DesignFileError) as exc:
        pw.Design.from_json(text)
    assert str(exc.value).startswith("design JSON: ") and len(str(exc.value)) < MAX_MESSAGE


def test_huge_integers_in_a_design_are_value_errors():
    # Design itself: an int beyond the float range is a ValueError naming the field, not an OverflowError
    with pytest.raises(ValueError, match=r"^h: must be finite"):
        pw.Design(h=10**400, rb=0.1, rp=0.13)
    with pytest.raises(ValueError, match=r"^stroke: values must be finite"):
        pw.Design.preset("paper-optimized", stroke=(10**400, 0.33))
    with pytest.raises(ValueError, match=r"^payload_mass: must be finite"):
        pw.Design.preset("paper-optimized", payload_mass=-(10**400))


def test_a_byte_order_mark_is_accepted_and_changes_nothing(tmp_path):
    d = pw.Design.preset("paper-initial").replace(gravity=(0.0, 0.0, 9.81), payload_com=(0.001, 0.0, 0.04))
    text = d.to_json()
    plain, bom = tmp_path / "plain.json", tmp_path / "bom.json"
    plain.write_text(text, encoding="utf-8")
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    a, b = pw.Design.from_json(plain), pw.Design.from_json(bom)
    assert a == b == d and a.name == b.name == d.name
    assert a.summary() == b.summary()  # every field, bit for bit


def test_the_size_cap_is_exact_and_the_read_bounded(tmp_path):
    text = pw.Design.preset("paper-initial").to_json()
    p = tmp_path / "padded.json"
    p.write_text(text + " " * (MAX_DESIGN_FILE_BYTES - len(text)))
    assert os.path.getsize(p) == MAX_DESIGN_FILE_BYTES
    assert pw.Design.from_json(p) == pw.Design.preset("paper-initial")
    p.write_text(text + " " * (MAX_DESIGN_FILE_BYTES + 1 - len(text)))
    with pytest.raises(DesignFileError, match="larger than"):
        pw.Design.from_json(p)
    if os.path.exists("/dev/zero"):  # an endless file: read up to the cap only
        t0 = time.monotonic()
        with pytest.raises(DesignFileError, match="larger than"):
            pw.Design.from_json("/dev/zero")
        assert time.monotonic() - t0 < 5.0


def test_valid_files_read_as_before(tmp_path):
    # the parse hooks give the same values json.loads gives (ints stay ints, floats bit for bit)
    text = '{"h": 0.2517, "rb": 0.1098, "rp": 0.1354, "density": 2700, "stroke": [0.17, 0.33], "delta": -0, ' \
           '"gravity": [0, 0, -9.81], "payload_com": [1e-3, 0, 5E-2], "max_force": 100.0}'
    ref = json.loads(text)
    d = pw.Design.from_json(text)
    assert d == pw.Design(**ref) and d.payload_com == (1e-3, 0.0, 5e-2)
    assert pw.Design.from_json('{"rb": 0.11, "name": "a [b] {c} \\" ["}').name == 'a [b] {c} " ['


def test_a_design_path_that_starts_like_json(tmp_path, capsys):
    f = tmp_path / "[site].json"
    pw.Design.preset("paper-initial").replace(name="site").to_json(f)
    code = main(["--json", "ik", "--design", str(f), "--angles-deg", "0", "0", "0"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["design"] == "site"


@pytest.mark.parametrize(("content", "words"), BAD_FILES, ids=[w[:30] for _, w in BAD_FILES])
def test_cli_design_bad_file_exits_2_in_process(content, words, tmp_path, capsys):
    f = tmp_path / "d.json"
    f.write_bytes(content)
    code = main(["--json", "ik", "--design", str(f), "--angles-deg", "0", "0", "0"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1
    msg = json.loads(lines[0])["error"]
    assert msg.startswith(f"parawrist ik: --design: design file {str(f)!r}: ") and words in msg, msg


@pytest.mark.parametrize("case", ["deep", "huge", "dup"])
def test_cli_design_bad_file_exits_2_in_a_process(case, tmp_path):
    content = {"deep": '{"h": ' + _deep(100_000) + "}", "huge": '{"h": 1' + "0" * 400 + "}",
               "dup": '{"h": 0.25, "h": 0.3}'}[case]
    f = tmp_path / "d.json"
    f.write_text(content)
    r = _cli("ik", "--design", str(f), "--angles-deg", "0", "0", "0")
    assert r.returncode == 2
    line = _one_error_line(r)
    assert line.startswith(f"parawrist ik: error: --design: design file {str(f)!r}: ")


def test_cli_design_with_a_byte_order_mark_runs(tmp_path):
    d = pw.Design.preset("paper-initial").replace(name="eave")
    f = tmp_path / "eave.json"
    f.write_bytes(b"\xef\xbb\xbf" + d.to_json().encode())
    r = _cli("--json", "ik", "--design", str(f), "--angles-deg", "3", "-4", "10")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["design"] == "eave" and out["legs"] == pw.ik(d, [0.05235987755982988, -0.06981317007977318,
                                                                0.17453292519943295]).tolist()


# ---------------------------------------------------------------------------- Ctrl-C while starting
#: A command that runs for seconds after its start (a 2 deg workspace map, one thread, nothing written).
LONG = ["workspace", "--step-deg", "2", "--workers", "1"]
#: The console script as pip writes it (``[project.scripts] parawrist = "parawrist.cli:main"``), with
#: ``{hook}`` before its import of parawrist.
SCRIPT = """import re
import sys
{hook}
from parawrist.cli import main
if __name__ == '__main__':
    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])
    sys.exit(main())
"""
#: Sends SIGINT to its own process when the module ``{target}`` is first imported.
TRIP = """import os, signal
class _Trip:
    def find_spec(self, name, path=None, target=None):
        if name == {target!r}:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, _Trip())
"""


def _console_script(tmp_path: pathlib.Path, hook: str = "") -> str:
    d = tmp_path / "bin"
    d.mkdir(exist_ok=True)
    script = d / "parawrist"
    script.write_text(SCRIPT.format(hook=hook))
    return str(script)


def _interrupt_after(argv: list[str], delay: float) -> tuple[int, str, bool]:
    """Start ``argv``, send SIGINT after ``delay`` s; (exit status, stderr, whether it still ran then)."""
    p = subprocess.Popen(argv, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_sigint_default)
    try:
        time.sleep(delay)
        running = p.poll() is None
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    assert p.returncode is not None
    return p.returncode, err, running


#: Delays from the start of the process, s.
DELAYS = (0.05, 0.1, 0.15, 0.25, 0.35, 0.5, 0.75, 1.0, 1.5)
#: Until when a Ctrl-C may still land in the interpreter's own start (site, runpy, the script's ``import
#: re``: 15 ms on an idle machine, 100 ms seen on a loaded one), before any line of parawrist runs: not the
#: package's to handle (Python prints its traceback).  From parawrist's first line on, a Ctrl-C is 130; the
#: first imports are also hit exactly by test_ctrl_c_at_each_import_exits_130.
INTERPRETER_START = 0.2


def _before_the_package(code: int, err: str) -> bool:
    """Whether an interrupted run was stopped before any line of parawrist ran (no frame of it)."""
    return code != 130 and "Traceback" in err and str(PKG) not in err and "KeyboardInterrupt" in err


@pytest.mark.parametrize("form", ["python -m parawrist", "console script"])
def test_ctrl_c_while_starting_exits_130_without_a_traceback(form, tmp_path):
    argv = ([sys.executable, "-m", "parawrist", *LONG] if form == "python -m parawrist"
            else [sys.executable, _console_script(tmp_path), *LONG])
    seen, early = [], []
    for delay in DELAYS:
        code, err, running = _interrupt_after(argv, delay)
        assert running, f"the command ended before {delay} s: pick a longer one"
        if delay <= INTERPRETER_START and _before_the_package(code, err):
            early.append(delay)
            continue
        seen.append((delay, code, err))
        assert code == 130, seen
        assert "Traceback" not in err and err.splitlines() in (
            ["parawrist: error: interrupted"], ["parawrist workspace: error: interrupted"]), seen
    assert len(seen) >= len(DELAYS) - 3, f"every Ctrl-C came before parawrist started: {early}"


@pytest.mark.parametrize("target", ["numpy", "numba", "scipy", "parawrist.design", "parawrist.kinematics",
                                    "parawrist.cli._common", "parawrist.cli.kinematics"])
def test_ctrl_c_at_each_import_exits_130(target, tmp_path):
    script = _console_script(tmp_path, TRIP.format(target=target))
    r = subprocess.run([sys.executable, script, "--json", "ik", "--angles-deg", "0", "0", "0"], env=_env(),
                       capture_output=True, text=True, timeout=120, preexec_fn=_sigint_default)
    assert r.returncode == 130, r.stderr
    assert r.stdout == "" and r.stderr.splitlines() == ['{"error": "parawrist: interrupted"}'], r.stderr


def test_ctrl_c_guard_only_for_the_command(tmp_path):
    # a program that imports parawrist gets its KeyboardInterrupt as usual, and its own handler is kept
    prog = ("import os, signal, sys\n" + TRIP.format(target="numba") +
            "try:\n    import parawrist.kinematics\nexcept KeyboardInterrupt:\n    print('caught')\n"
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)\n")
    f = tmp_path / "user_program.py"
    f.write_text(prog)
    r = subprocess.run([sys.executable, str(f)], env=_env(), capture_output=True, text=True, timeout=120,
                       preexec_fn=_sigint_default)
    assert r.returncode == 0 and r.stdout.split() == ["caught", "True"], r.stderr
    # and the command hands Ctrl-C back to Python once main runs
    from parawrist import _end_startup, _interrupted_while_starting, _module_after_m
    old = signal.signal(signal.SIGINT, _interrupted_while_starting)
    try:
        _end_startup()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, old)
    exe = sys.executable
    assert _module_after_m([exe, "-m", "parawrist", "ik"]) == "parawrist"
    assert _module_after_m([exe, "-mparawrist"]) == "parawrist"
    assert _module_after_m([exe, "-X", "importtime", "-Im", "parawrist"]) == "parawrist"
    assert _module_after_m([exe, "-Ximporttime", "-m", "pytest"]) == "pytest"
    assert _module_after_m([exe, "-W", "ignore", "-c", "pass", "-m", "parawrist"]) is None
    assert _module_after_m([exe, "script.py", "-m", "parawrist"]) is None


# ---------------------------------------------------------------------------- --out: a previous run
#: The files each command writes into --out (figures included).
RUNS = {
    "sentry": ["metrics.json", "report.html", "timings.json", "trajectory_pid.csv", "trajectory_running_pid.csv",
               "fig6_pid.png", "fig8_ground_map.png", "pointing_error.png", "variants.png", "chatter.png",
               "forces.png", "legs.png", "leg_speed.png", "animation.gif"],
    "sentry --study robustness": ["report.html", "robustness.json", "robustness_tracks.png", "timings.json"],
    "sentry --study robustness --no-figures": ["report.html", "robustness.json", "timings.json"],
    "optimize": ["convergence.png", "design.json", "result.json", "timings.json", "pareto.csv", "pareto.png"],
    "workspace": ["metrics.json", "workspace_3d.png", "pointing.png", "pointing.svg", "comparison.png"],
}


@pytest.mark.parametrize("command", list(RUNS))
def test_every_commands_output_is_a_previous_run(command, tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    for n in RUNS[command]:
        (d / n).write_text("old")
    for names in (RUNS[command], [n for n in RUNS[command] if not n.endswith(".json")]):
        # the whole run (it holds a marker), and what a killed older version could leave (only its names)
        for n in os.listdir(d):
            os.unlink(d / n)
        for n in names:
            (d / n).write_text("old")
        with _io.OutputDir(d) as od:
            (pathlib.Path(od.stage) / "new.json").write_text("new")
        assert os.listdir(d) == ["new.json"] and os.listdir(tmp_path) == ["out"]
    for n in ("robustness.json", "timings.json"):  # a marker with a file of the user's: still a run
        d2 = tmp_path / f"with_{n}"
        d2.mkdir()
        (d2 / n).write_text("{}")
        (d2 / "notes.txt").write_text("mine")
        _io.OutputDir(d2).discard()


def test_a_directory_of_the_users_is_still_refused(tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("keep")
    (d / "robustness_tracks.png").write_text("a figure of a run, but notes.txt is not")
    with pytest.raises(ValueError, match="holds no parawrist run"):
        _io.OutputDir(d)
    assert sorted(os.listdir(d)) == ["notes.txt", "robustness_tracks.png"] and os.listdir(tmp_path) == ["mine"]


def _written_names() -> set[str]:
    """Every literal file name the commands and report writers use for a file in ``--out``."""
    names = set()
    for sub in ("cli", "report"):
        for path in sorted((PKG / sub).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                        re.fullmatch(r"[a-z0-9_{}]+\.(png|svg|gif|csv|json|html)", node.value):
                    names.add(node.value)
                elif isinstance(node, ast.JoinedStr):  # f"trajectory_{v}_{c}.csv"
                    parts = [v.value if isinstance(v, ast.Constant) else "x" for v in node.values]
                    text = "".join(str(p) for p in parts)
                    if re.fullmatch(r"[a-z0-9_]+\.(png|svg|gif|csv|json|html)", text):
                        names.add(text)
    return names


def test_every_name_a_command_writes_is_known_as_a_run_entry():
    names = _written_names()
    assert {"robustness.json", "robustness_tracks.png", "metrics.json", "trajectory_x_x.csv"} <= names
    unknown = sorted(n for n in names if not _io._RUN_ENTRY.match(n))
    assert not unknown, f"add these to parawrist._io._RUN_ENTRY (a run writes them): {unknown}"


def test_sentry_robustness_twice_on_the_same_directory(tmp_path):
    # the cheapest battery (about 8 s); the second run replaces the first
    d = tmp_path / "R"
    stamps = []
    for _ in range(2):
        r = _cli("--json", "sentry", "--study", "robustness", "--quick", "--no-figures", "--controllers", "pid",
                 "--out", str(d), timeout=600)
        assert r.returncode == 0, r.stderr
        assert sorted(os.listdir(d)) == ["report.html", "robustness.json", "timings.json"]
        stamps.append(os.stat(d / "timings.json").st_ino)
    assert stamps[0] != stamps[1] and os.listdir(tmp_path) == ["R"]  # replaced, no staging left


# ---------------------------------------------------------------------------- --out: a path that cannot be made
def _refused_out(out: str, *, as_json: bool = False) -> str:
    t0 = time.monotonic()
    r = _cli(*(["--json"] if as_json else []), "workspace", "--step-deg", "1", "--out", out)
    assert r.returncode == 2, r.stderr
    line = _one_error_line(r, as_json)
    assert time.monotonic() - t0 < 60  # refused before the map (a 1 deg map takes half a minute)
    return line


def test_out_in_proc_exits_2(tmp_path):
    if not os.path.isdir("/proc/self"):
        pytest.skip("no /proc")
    line = _refused_out("/proc/x")
    assert line.startswith("parawrist workspace: error: --out: cannot create '/proc/x'") and "/proc" in line, line
    msg = _refused_out("/proc/x", as_json=True)
    assert msg.startswith("parawrist workspace: --out: cannot create '/proc/x'")


def test_out_under_a_file_exits_2(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    line = _refused_out(str(f / "sub"))
    assert f"--out: cannot create directory {str(f)!r}" in line and "is a file" in line, line
    line = _refused_out(str(f))
    assert f"--out: {str(f)!r} is not a directory" in line
    assert f.read_text() == "x" and os.listdir(tmp_path) == ["afile"]


def test_out_names_too_long_exit_2_and_make_nothing(tmp_path):
    line = _refused_out(str(tmp_path / ("n" * 256)))
    assert "is too long (256 bytes" in line, line
    line = _refused_out(str(tmp_path / ("n" * 240)))  # a valid name, but its staging name is not
    assert "is too long (240 bytes): the run is staged next to it" in line, line
    deep = tmp_path.joinpath(*(["d" * 200] * 21))
    line = _refused_out(str(deep))
    assert "--out: the path" in line and "is too long" in line, line
    assert os.listdir(tmp_path) == []  # none of the parents was made


def test_out_on_a_read_only_file_system_exits_2(read_only_disk):
    line = _refused_out(str(read_only_disk / "out"))
    assert "--out: cannot create" in line and "read-only file system" in line.lower(), line
    line = _refused_out(str(read_only_disk / "a" / "out"))
    assert f"--out: cannot create directory {str(read_only_disk / 'a')!r}" in line and "ead-only" in line, line


@pytest.mark.parametrize(("err", "kind"), [
    (errno.EACCES, ValueError), (errno.EPERM, ValueError), (errno.EROFS, ValueError), (errno.ENOENT, ValueError),
    (errno.ENAMETOOLONG, ValueError), (errno.ENOSPC, _io.OutputError), (errno.EDQUOT, _io.OutputError),
    (errno.EIO, _io.OutputError),
])
def test_staging_failures_are_bad_arguments_unless_the_disk_fails(err, kind, tmp_path, monkeypatch):
    def mkdtemp(*a, **k):
        raise OSError(err, os.strerror(err))

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
    with pytest.raises(kind) as exc:
        _io.OutputDir(tmp_path / "out")
    if kind is ValueError:
        assert str(exc.value).startswith(f"--out: cannot create {str(tmp_path / 'out')!r}")
        assert os.strerror(err) in str(exc.value)
    else:
        assert exc.value.filename == str(tmp_path / "out") and _io.is_output_failure(exc.value)
    assert os.listdir(tmp_path) == []


def test_cli_out_permission_denied_exits_2(tmp_path, monkeypatch, capsys):
    def mkdtemp(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
    code = main(["workspace", "--step-deg", "10", "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.splitlines() == [f"parawrist workspace: error: --out: cannot create {str(tmp_path / 'out')!r} (the run "
                                f"is staged in {str(tmp_path)!r} and moved there): Permission denied (no permission "
                                "to create a directory there)"]
