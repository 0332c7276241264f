"""Start-up cost (issue 19): ``import parawrist`` and the command load only what they use, and the
first run says what numba compiles."""

from __future__ import annotations

import importlib
import io
import os
import subprocess
import sys
import textwrap

import numba as nb
import pytest

import parawrist as pw
from parawrist import cli
from parawrist._core import jit

SRC = os.path.join(os.path.dirname(__file__), os.pardir, "src")
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "dask", "pymoo")


def _run(code: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=os.path.abspath(SRC))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=env, timeout=600, check=False)


def test_the_lazy_table_is_the_public_api():
    assert set(pw._LAZY) | {"__version__"} == set(pw.__all__)
    assert set(pw.__all__) <= set(dir(pw))
    for name, module in pw._LAZY.items():
        mod = importlib.import_module(module, "parawrist")
        assert getattr(pw, name) is (mod if module == "." + name else getattr(mod, name)), name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        pw.no_such_name  # noqa: B018


@pytest.mark.parametrize("package", ["parawrist.kinematics", "parawrist.kinematics.forward"])
def test_lazy_subpackages_keep_their_names(package):
    mod = importlib.import_module(package)
    assert set(mod.__all__) <= set(dir(mod))
    for name in mod.__all__:
        assert callable(getattr(mod, name)) or isinstance(getattr(mod, name), type), name
    assert callable(importlib.import_module("parawrist.kinematics").jacobian)  # the function, not the module


def test_import_and_version_load_nothing_heavy():
    r = _run(f"""
        import sys
        import parawrist
        after_import = sorted(m for m in {HEAVY!r} if m in sys.modules)
        from parawrist.cli import main
        status = main(["--version"])
        print(after_import, "numba" in sys.modules, "scipy" in sys.modules, status)
    """)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["parawrist 0.1.0", "[] False False 0"]


def test_a_command_loads_only_its_module():
    r = _run("""
        import sys
        from parawrist.cli import main
        status = main(["--json", "ik", "--angles-deg", "10", "5", "0"])
        print(status, sorted(m for m in sys.modules if m.startswith("parawrist.cli.")))
    """)
    assert r.returncode == 0, r.stderr
    out, loaded = r.stdout.splitlines()
    assert '"legs": [0.24120702609240877, 0.2788398732737888, 0.23862009713185145]' in out
    assert loaded == "0 ['parawrist.cli._common', 'parawrist.cli.kinematics']"


def test_the_help_lines_are_the_modules():
    full = next(a for a in cli.build_parser()._actions if a.dest == "command")
    assert [(c.dest, c.help) for c in full._choices_actions] == [(n, h) for n, (_, h) in cli.COMMANDS.items()]
    for argv in (["--help"], [], ["--json", "ik", "--angles-deg", "1", "2", "3"], ["sentry"], ["nosuch"]):
        assert cli.build_parser(argv).format_help() == cli.build_parser().format_help(), argv


@pytest.mark.parametrize("argv,word", [(["--json", "ik"], "ik"), (["--version"], None), (["--", "ik"], None),
                                       (["-h", "fk-track", "x"], "fk-track")])
def test_command_of(argv, word):
    assert cli.command_of(argv) == word


def test_a_compile_is_reported_once_per_module_and_a_cache_load_is_not():
    stream = io.StringIO()
    ns = {"__name__": "parawrist._probe_for_test"}  # a kernel of a parawrist module, not cached
    exec("def twice(x):\n    return 2 * x\n", ns)
    kernel = nb.njit(ns["twice"])
    jit.report_compiles(stream)
    try:
        assert kernel(2) == 4 and kernel(2.5) == 5.0  # two compiles, one module
    finally:
        jit.report_compiles(None)
    assert stream.getvalue() == "parawrist: compiling parawrist._probe_for_test kernels (first run only) ...\n"
    assert kernel(3j) == 6j and stream.getvalue().count("\n") == 1  # no longer reported
    code = """
        import sys
        from parawrist._core.jit import report_compiles
        report_compiles(sys.stdout)
        import parawrist as pw
        print(pw.ik(pw.Design.preset("paper-optimized"), [0.1, 0.05, 0.0]).tolist())
    """
    _run(code)  # fills the cache if it was not
    second = _run(code)
    assert second.returncode == 0, second.stderr
    assert "compiling" not in second.stdout and second.stdout.startswith("["), second.stdout


def test_a_ctrl_c_wrapped_by_an_import_is_an_interrupt(monkeypatch, capsys):
    """Python 3.11 wraps an exception raised inside ``__set_name__`` in a RuntimeError: a Ctrl-C while
    matplotlib imports (its class bodies) arrived as ``RuntimeError: Error calling __set_name__ ...``
    with a traceback and exit 1; it is an interrupt (130, one line)."""
    from parawrist import cli

    def wrapped(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as k:
            raise RuntimeError("Error calling __set_name__ on '_axis_method_wrapper'") from k

    parser = cli.build_parser(["ik", "--angles-deg", "0", "0", "0"])
    parser._subparsers._group_actions[0].choices["ik"].set_defaults(func=wrapped)  # the command, wrapped
    monkeypatch.setattr(cli, "build_parser", lambda argv=None: parser)
    assert cli.main(["ik", "--angles-deg", "0", "0", "0"]) == 130
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == ["parawrist ik: error: interrupted"]
    assert cli._from_interrupt(RuntimeError("x")) is False
