"""The JIT options every compiled kernel uses (internal).

``cache=True`` writes the compiled code next to the sources, so only the first import of a
fresh install pays the compilation; ``nogil=True`` lets the chunked thread runners use both
cores; ``fastmath=False`` keeps IEEE semantics (the identities the tests check hold to 1e-15).

Where the cache goes is numba's choice first: ``NUMBA_CACHE_DIR`` if set and writable, else
``__pycache__`` beside the sources, else numba's per-user cache (``$XDG_CACHE_HOME/numba``,
default ``~/.cache/numba``).  When none of these is writable (a read-only system install run by a
user whose home is read-only too), numba would refuse to decorate the first kernel ("cannot cache
function ...: no locator available") and the package could not be imported; :func:`cache_dir`
then picks a private directory under the system's temporary directory, and if even that cannot
be had the kernels are compiled on every run, without a cache.  The normal case (a writable
checkout or install, or a writable home) is left exactly as numba does it.
"""

from __future__ import annotations

import os
import stat
import tempfile
import threading
from collections.abc import Iterable
from typing import Any, TextIO, TypedDict

import numba as nb
from numba.core import event as _event

#: numba's settings (set from the ``NUMBA_*`` environment at run time: untyped for the type checker)
_config: Any = nb.config


class _JitOptions(TypedDict):
    """The keyword arguments :data:`JIT` passes to ``numba.njit`` (typed so the stubs accept them)."""

    cache: bool
    nogil: bool
    fastmath: bool


def _probe() -> None:  # pragma: no cover - never called, only decorated
    """A function in this directory (where every kernel lives) for :func:`numba_can_cache`."""


def numba_can_cache() -> bool:
    """Whether numba finds a writable cache for a kernel of this directory (``parawrist/_core``).

    Decorating with ``cache=True`` is what numba checks (it compiles nothing): numba raises
    ``RuntimeError("cannot cache function ...: no locator available ...")`` when neither
    ``NUMBA_CACHE_DIR``, nor ``__pycache__`` beside the sources, nor its per-user cache is writable.
    """
    try:
        nb.njit(cache=True)(_probe)
    except RuntimeError as e:
        if "no locator available" not in str(e):
            raise
        return False
    return True


def _private_dir(path: str) -> bool:
    """Create ``path`` (mode 0700) if missing; True if it is a directory of this user that no one
    else can write (the cache holds code that is loaded: a directory another user prepared in a
    shared ``/tmp`` must not be used) and a file can be created in it."""
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        st = os.lstat(path)
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            return False
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def cache_dir(candidates: Iterable[str] | None = None) -> str | None:
    """The first usable directory for numba's cache among ``candidates`` (default: one per user
    under the system's temporary directory, ``<tmp>/parawrist-numba-<uid>``), None if none is.
    Only called when :func:`numba_can_cache` is False."""
    if candidates is None:
        try:
            candidates = [os.path.join(tempfile.gettempdir(), f"parawrist-numba-{os.getuid()}")]
        except OSError:  # no usable temporary directory at all
            return None
    return next((d for d in candidates if _private_dir(d)), None)


def _configure_cache() -> bool:
    """Whether the kernels can be cached; when numba's own places are not writable, point numba at
    :func:`cache_dir` (``numba.config.CACHE_DIR`` is read at each decoration, and numba re-reads
    its settings from the ``NUMBA_*`` environment when that changes: set both so that the
    kernels decorated later, e.g. a fuzzy overload compiled at its first use, see the same)."""
    if numba_can_cache():
        return True
    path = cache_dir()
    if path is None:
        return False
    env, setting = os.environ.get("NUMBA_CACHE_DIR"), _config.CACHE_DIR
    os.environ["NUMBA_CACHE_DIR"] = _config.CACHE_DIR = path
    if numba_can_cache():
        return True
    # not even there: put numba's settings back as they were, and compile without a cache
    if env is None:
        del os.environ["NUMBA_CACHE_DIR"]
    else:
        os.environ["NUMBA_CACHE_DIR"] = env
    _config.CACHE_DIR = setting
    return False


#: Whether the compiled kernels are cached on disk (False only when no writable place exists).
CACHE = _configure_cache()

JIT: _JitOptions = dict(cache=CACHE, nogil=True, fastmath=False)

njit = nb.njit(**JIT)
njit_inline = nb.njit(inline="always", **JIT)



class _CompileReporter(_event.Listener):
    """Say, once per module, that numba compiles its kernels (a cache miss): numba fires
    ``numba:compile`` only when it compiles, not when it loads a kernel from its cache."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.seen: set[str] = set()
        self.lock = threading.Lock()

    def on_start(self, event: Any) -> None:
        dispatcher = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", None) or ""
        if not module.startswith("parawrist"):  # numba's own helpers, compiled for a kernel
            return
        with self.lock:
            if module in self.seen:
                return
            self.seen.add(module)
        try:
            self.stream.write(f"parawrist: compiling {module} kernels (first run only) ...\n")
            self.stream.flush()
        except (OSError, ValueError):  # stderr gone: the note is not worth failing for
            pass

    def on_end(self, event: Any) -> None:
        pass


_reporter: _CompileReporter | None = None


def report_compiles(stream: TextIO | None) -> None:
    """From now on write ``parawrist: compiling <module> kernels (first run only) ...`` on ``stream``
    the first time numba compiles a kernel of a module (not when it loads one from its cache);
    ``None`` stops it.  The command does this with ``--progress``."""
    global _reporter
    if _reporter is not None:
        _event.unregister("numba:compile", _reporter)
        _reporter = None
    if stream is not None:
        _reporter = _CompileReporter(stream)
        _event.register("numba:compile", _reporter)


__all__ = ["CACHE", "JIT", "cache_dir", "njit", "njit_inline", "numba_can_cache", "report_compiles"]
