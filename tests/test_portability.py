"""The package on machines and installs other than the developer's (issue 17).

A read-only install: numba caches the compiled kernels in ``NUMBA_CACHE_DIR``, else beside the
sources, else in the user's cache (``~/.cache/numba``); with none of these writable it used to refuse
to decorate the first kernel, so ``import parawrist`` failed ("cannot cache function ...: no locator
available").  ``parawrist._core.jit`` then uses a private directory under the temporary directory,
else compiles without a cache.  Each case runs a copy of the package in a fresh interpreter (a cold
compile of what ``ik`` needs, a few seconds).  Being root does not stop a write into a read-only
directory, so the copy's ``__pycache__`` and the home's ``.cache`` are files (nothing can be created
under them, for root too), besides ``chmod -R a-w``.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import jit

Q = [0.1, -0.2, 0.3]  # rad
CHILD = """
import json, os
PRELUDE
import parawrist as pw
from parawrist._core import jit
legs = pw.ik(pw.Design.preset("paper-optimized"), Q)
print(json.dumps({"file": pw.__file__, "cache": jit.CACHE, "cache_dir": os.environ.get("NUMBA_CACHE_DIR"),
                  "legs": [float(x).hex() for x in legs]}))
""".replace("Q)", f"{Q!r})")


def files_under(path):
    return sorted(os.path.relpath(os.path.join(d, f), path) for d, _, fs in os.walk(path) for f in fs)


@pytest.fixture
def install(tmp_path):
    """A copy of the package (``tmp/pkg/parawrist``), without compiled files; made read-only by
    :func:`read_only`, made writable again after the test (for the cleanup)."""
    src = os.path.dirname(pw.__file__)
    dst = tmp_path / "pkg" / "parawrist"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    yield dst.parent
    for d, _, fs in os.walk(tmp_path):
        os.chmod(d, stat.S_IRWXU)
        for f in fs:
            p = os.path.join(d, f)
            if not os.path.islink(p):
                os.chmod(p, stat.S_IRUSR | stat.S_IWUSR)


def read_only(root):
    """No cache can be written under ``root``: every directory's ``__pycache__`` a file, all read-only."""
    for d, _, _ in os.walk(root):
        with open(os.path.join(d, "__pycache__"), "w", encoding="utf-8"):
            pass
    for d, _, fs in os.walk(root):
        for f in fs:
            os.chmod(os.path.join(d, f), stat.S_IRUSR)
        os.chmod(d, stat.S_IRUSR | stat.S_IXUSR)


def run_child(pkg, home, tmp, prelude=""):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    env.update(HOME=str(home), TMPDIR=str(tmp), PYTHONPATH=str(pkg))
    proc = subprocess.run([sys.executable, "-c", CHILD.replace("PRELUDE", prelude)], env=env, cwd=str(tmp),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["file"] == os.path.join(str(pkg), "parawrist", "__init__.py")  # the copy, not the checkout
    legs = pw.ik(pw.Design.preset("paper-optimized"), Q)
    assert out["legs"] == [float(x).hex() for x in legs]  # the same kernels, bit for bit
    return out


@pytest.fixture
def dirs(tmp_path):
    home, tmp = tmp_path / "home", tmp_path / "tmp"
    home.mkdir()
    tmp.mkdir()
    return home, tmp


def test_a_writable_install_caches_beside_its_sources(install, dirs):
    home, tmp = dirs
    out = run_child(install, home, tmp)
    assert out["cache"] and out["cache_dir"] is None  # numba's own choice, untouched
    assert any(f.startswith("parawrist/_core/__pycache__/") and f.endswith(".nbi") for f in files_under(install))
    assert files_under(home) == [] and files_under(tmp) == []


def test_a_read_only_install_caches_in_the_users_cache(install, dirs):
    home, tmp = dirs
    read_only(install)
    out = run_child(install, home, tmp)
    assert out["cache"] and out["cache_dir"] is None  # numba's per-user cache: ~/.cache/numba
    cached = files_under(home)
    assert cached and all(f.startswith(".cache/numba/_core_") for f in cached) and files_under(tmp) == []
    assert not any(f.endswith((".nbi", ".nbc")) for f in files_under(install))


def test_a_read_only_install_and_home_cache_in_a_private_temporary_directory(install, dirs):
    home, tmp = dirs
    read_only(install)
    (home / ".cache").write_text("", encoding="utf-8")  # nothing can be made under ~/.cache
    out = run_child(install, home, tmp)  # used to fail: "cannot cache function ...: no locator available"
    private = tmp / f"parawrist-numba-{os.getuid()}"
    assert out["cache"] and out["cache_dir"] == str(private)
    assert stat.S_IMODE(private.stat().st_mode) == 0o700
    assert any(f.endswith(".nbi") for f in files_under(private)) and files_under(home) == [".cache"]
    run_child(install, home, tmp)  # again, from that cache


def test_with_no_writable_place_the_kernels_compile_without_a_cache(install, dirs):
    home, tmp = dirs
    read_only(install)
    (home / ".cache").write_text("", encoding="utf-8")
    # the temporary directory (TMPDIR, else /tmp, ...) unusable too: tempfile's choice set to a file's child
    out = run_child(install, home, tmp, prelude=f"import tempfile; tempfile.tempdir = {str(home / '.cache' / 'x')!r}")
    assert not out["cache"] and out["cache_dir"] is None
    assert files_under(tmp) == [] and files_under(home) == [".cache"]


def test_cache_dir_takes_only_a_private_writable_directory(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("", encoding="utf-8")
    assert jit.cache_dir([str(blocked / "numba")]) is None  # under a file: cannot be made
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)  # another user could have put code there
    assert jit.cache_dir([str(shared)]) is None
    mine = tmp_path / "a" / "b"
    assert jit.cache_dir([str(blocked / "x"), str(shared), str(mine)]) == str(mine)
    assert stat.S_IMODE(mine.stat().st_mode) == 0o700


def test_the_in_tree_cache_is_numbas_own_choice():
    """Here (a writable checkout) nothing is changed: numba's settings are the environment's."""
    assert jit.CACHE and jit.JIT["cache"] and jit.numba_can_cache()
    import numba
    assert numba.config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")
    assert np.isfinite(pw.ik(pw.Design.preset("paper-optimized"), Q)).all()
