"""Output helpers shared by the commands (internal): the output directory and atomic writes."""

from __future__ import annotations

import os
import tempfile


def ensure_out_dir(out, flag: str = "--out") -> str:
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
