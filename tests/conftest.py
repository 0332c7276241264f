import contextlib
import math
import shutil
import subprocess

import numpy as np
import pytest

import parawrist as pw


@pytest.fixture(params=pw.Design.preset_names())
def preset(request):
    return pw.Design.preset(request.param)


@pytest.fixture
def optimized():
    return pw.Design.preset("paper-optimized")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@contextlib.contextmanager
def tmpfs(disk, options="size=64k"):
    """Mount a small tmpfs (mount ``options``) on the existing directory ``disk`` for the ``with``
    block and unmount it after (lazily if it is busy); skip the test where mounting is impossible
    (no ``mount`` command, no privilege)."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(disk)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        if subprocess.run(["umount", str(disk)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(disk)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 64 KiB tmpfs mounted at ``tmp_path/disk`` (skipped where mounting is impossible)."""
    (tmp_path / "disk").mkdir()
    with tmpfs(tmp_path / "disk") as disk:
        yield disk


@pytest.fixture
def read_only_disk(tmp_path):
    """A read-only tmpfs mounted at ``tmp_path/ro`` (skipped where mounting is impossible)."""
    (tmp_path / "ro").mkdir()
    with tmpfs(tmp_path / "ro", "ro,size=64k") as disk:
        yield disk


# ---------------------------------------------------------------------------- numbers stored on disk
#: How close a number computed here must be, relative, to one stored on disk (``tests/data``) or
#: computed on another machine.  Such numbers are not bit-reproducible: the C maths library picks its
#: sin, cos, atan, ... by CPU (glibc: an FMA version or not), and a closed loop amplifies their
#: last-bit differences.  Measured for the 55 s default scenario (issue 17): the stored reference
#: (made on another machine) and an AMD EPYC with glibc 2.36 differ by up to 2.2e-8 (the kinematic
#: controller's rms_leg_error_mm), that machine's two libm code paths by 1.6e-10 (with
#: ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2``; numba's ``NUMBA_CPU_NAME=generic`` gives the same bits).
#: 1e-6 is 45 times the largest and still catches a real change: a plant mass 1e-6 off moves some
#: metric of every controller by >= 3e-6, one 1e-4 off or a target 1e-6 faster by >= 3e-4.
#: Bit-identity of two computations in one process is checked exactly elsewhere; this tolerance is
#: for numbers that crossed machines only.
STORED_REL_TOL = 1e-6


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "stored_numbers: compares with numbers stored on disk or made on another machine, within "
                   "STORED_REL_TOL (tests/conftest.py); CI runs these again on the maths library's other code "
                   "paths (make test-stored)")


def _stored_mismatches(got, stored, slack=None, *, where="", abs_tol=0.0):
    """Where ``got`` differs from ``stored`` (nested dicts / lists of JSON values): a list of
    ``"path: got != stored"`` lines, empty if they match.  Floats match within :data:`STORED_REL_TOL`
    relative, or within ``slack[key]`` absolute for a key (at any depth) that counts samples (its
    quantum, one sample: a sample that crosses a threshold, e.g. the field of view, by a last-bit
    difference is a last-bit effect too); keys, lengths, None, booleans, integers and strings must be
    equal."""
    slack = slack or {}
    if isinstance(stored, dict) and isinstance(got, dict):
        if set(got) != set(stored):
            return [f"{where or '/'}: keys {sorted(set(got) ^ set(stored))} in one only"]
        return [m for k in stored for m in _stored_mismatches(got[k], stored[k], slack, where=f"{where}/{k}",
                                                               abs_tol=slack.get(k, abs_tol))]
    if isinstance(stored, list) and isinstance(got, list):
        if len(got) != len(stored):
            return [f"{where}: {len(got)} values, stored {len(stored)}"]
        return [m for i, (g, s) in enumerate(zip(got, stored))
                for m in _stored_mismatches(g, s, slack, where=f"{where}[{i}]", abs_tol=abs_tol)]
    if type(got) is float and type(stored) is float:
        if math.isclose(got, stored, rel_tol=STORED_REL_TOL, abs_tol=abs_tol):
            return []
        return [f"{where}: {got!r} != {stored!r} (relative {abs(got - stored) / max(abs(got), abs(stored)):.1e})"]
    if type(got) is type(stored) and got == stored:
        return []
    return [f"{where}: {got!r} != {stored!r}"]


@pytest.fixture
def stored_mismatches():
    """:func:`_stored_mismatches`: ``stored_mismatches(got, stored, slack=None)``, the one comparison
    with numbers stored on disk (tolerance :data:`STORED_REL_TOL`)."""
    return _stored_mismatches
