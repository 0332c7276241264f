"""Helpers shared by the commands and the report writers (internal).

JSON-ready values, the output directory, and atomic writes (nothing half-written is ever left
at a path).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from typing import IO, Any

import numpy as np


def ensure_out_dir(out: str | os.PathLike | None, flag: str = "--out") -> str:
    """Create ``out`` if needed and check it is a writable directory; return its absolute path.

    Raises ``ValueError`` naming ``flag`` with the reason (what the command line turns into exit 2).
    """
    if out is None or str(out) == "":
        raise ValueError(f"{flag}: an output directory is required")
    out = os.path.abspath(os.fspath(out))
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{flag}: cannot create directory {out!r}: {exc.strerror or exc}") from None
    if not os.path.isdir(out):
        raise ValueError(f"{flag}: {out!r} is not a directory")
    try:  # the only reliable test of writability
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{flag}: directory {out!r} is not writable: {exc.strerror or exc}") from None
    return out


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    m = os.umask(0o022)
    os.umask(m)
    return m


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb", **kw: Any) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path`` for writing; on success it replaces ``path``.

    The file gets the usual permissions (0666 less the umask); on any failure the temporary
    file is removed and ``path`` is untouched.
    """
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=d)
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> str:
    """Write ``text`` (UTF-8, line ends as given) to ``path`` atomically; return the path."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return os.fspath(path)


def write_json(path: str | os.PathLike, obj: Any) -> str:
    """Write ``obj`` (already :func:`plain`) as indented JSON plus a newline, atomically; return the path."""
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def plain(x: Any) -> Any:
    """A copy of ``x`` with NumPy scalars and arrays turned into Python ones, tuples into lists
    and non-finite floats into None (JSON has no NaN or infinity).

    Result objects with a ``to_dict()`` (the typed metrics) and other read-only mappings are
    turned into dicts first, so they serialise to the same keys as the dicts they replace.
    """
    if hasattr(x, "to_dict") and callable(x.to_dict):
        x = x.to_dict()
    if isinstance(x, Mapping):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x
