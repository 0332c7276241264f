"""Helpers shared by the commands and the report writers (internal).

JSON-ready values, atomic writes (nothing half-written is ever left at a path) and the output
directory of a run, replaced whole (:class:`OutputDir`).

How an output directory ``DIR`` is replaced (``parawrist sentry | workspace | optimize --out DIR``)
-------------------------------------------------------------------------------------------------
1. The command checks ``DIR``: it must be missing, empty, or hold a previous run (one of
   :data:`RUN_MARKERS` -- every command writes one: ``metrics.json`` (``sentry``, ``workspace``),
   ``result.json`` (``optimize``), ``robustness.json`` (``sentry --study``), ``timings.json`` -- or only
   names a run writes); a directory with other content is refused (``ValueError`` naming ``--out``),
   because it is replaced as a whole. A symbolic link ``DIR`` is followed (its target is replaced); a
   mount point is refused. So is a ``DIR`` that cannot be made because of the path itself (a parent
   that is a file, a read-only file system, no permission, a name too long, a directory such as
   ``/proc`` where nothing can be made): a ``ValueError`` naming ``--out``, before any work is done.
   A ``DIR`` that holds, at any depth, an input file of the run (``--design FILE.json``, ``--track
   FILE.csv``, ...: :func:`set_run_inputs`, filled by the command line's parser with every option value
   that names an existing file) is refused too (``ValueError`` naming ``--out``, the file and its option).
2. It removes the staging left by killed runs of the same ``DIR`` (below) and makes its own
   staging directory next to ``DIR``: ``.DIR.parawrist-<pid>-<random>/``, in the same parent, so
   on the same file system. It holds an exclusive ``flock`` on it while it runs.
3. Every file is written into the staging directory (each file atomically, :func:`atomic_open`).
4. Commit: first the entries of the old ``DIR`` that are not a run's (names outside :data:`_RUN_ENTRY`:
   a ``notes.txt``, a folder of the user's) are hard-linked into the staging directory (copied where
   linking fails; nothing is moved, so a kill at any instant leaves them in ``DIR``): a run replaces
   only the files a run writes and never deletes a file the user brought.  A user's entry with the name
   of a file the run wrote refuses the commit (``ValueError``, ``DIR`` as it was).  Then one
   ``renameat2(RENAME_EXCHANGE)`` swaps the staging directory and ``DIR`` (Linux
   3.15+, on ext4, xfs, btrfs, tmpfs, overlayfs, ...), or a ``rename`` when ``DIR`` does not exist
   yet. A rename is atomic, so ``DIR`` names the old complete run before it and the new complete
   run after it: a ``SIGKILL`` at any instant never leaves a mix. The old run, now at the staging
   name, is then removed. ``SIGINT`` is held back during the commit (it is one system call and a
   removal; an interrupt in it takes effect once it is done).
5. On any failure or ``KeyboardInterrupt`` before the commit, the staging directory is removed and
   ``DIR`` is left as it was.

A staging directory is a leftover (of a run killed by ``SIGKILL``, a power cut, ...) when nobody
holds its lock (the kernel drops a lock when its process dies, however it dies) and either the
pid in its name is not running or it is older than :data:`STALE_AFTER_S`; the next run of the same
``DIR`` removes it. One in use by a live run is never touched.

Where ``RENAME_EXCHANGE`` is missing (other systems, some network file systems) the commit falls
back to two renames (``DIR`` to ``.DIR.parawrist-<pid>-<random>-old``, the staging directory to
``DIR``): still never a mix, but a kill between them leaves ``DIR`` missing, with the old run under
the ``-old`` name, until the next run of ``DIR`` renames it back.

The file system of ``DIR`` needs room for both runs while the new one is staged (the old one is
removed only after the swap); when it is full, the run fails (:class:`OutputError` naming the
file, exit status 74 on the command line) and ``DIR`` keeps the old run.  Nothing is fsync'ed:
the guarantee is against the process being killed, not against a power cut.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import math
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from typing import IO, Any

import numpy as np

try:  # POSIX; elsewhere staging is judged by its pid alone
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["OutputError", "OutputDir", "set_run_inputs", "note_interrupt", "check_interrupt", "atomic_open", "atomic_write_text", "write_json",
           "plain", "STALE_AFTER_S"]

#: A staging directory nobody holds locked is a leftover once it is this old, s, even if the pid in its
#: name runs (a reused pid).  A live run locks its staging directory microseconds after making it.
STALE_AFTER_S = 60.0
#: Tag between ``.DIR`` and ``<pid>-<random>`` in the name of a staging directory.
STAGE_TAG = ".parawrist-"
#: Files whose presence marks a directory as the output of a parawrist run: each command writes one
#: (``sentry`` and ``workspace`` ``metrics.json``, ``optimize`` ``result.json``, ``sentry --study``
#: ``robustness.json``; all but ``workspace`` also ``timings.json``).
RUN_MARKERS = ("metrics.json", "result.json", "robustness.json", "timings.json")
#: Names a parawrist run writes (or its older versions left behind): a directory holding only these
#: may be replaced whole (a killed older version could leave some files without its ``metrics.json``).
_RUN_ENTRY = re.compile(
    r"^(\.(tmp|sentry|probe)-.+|trajectory_\w+\.csv|pareto\.(csv|png)|report\.html|animation\.gif"
    r"|(metrics|result|timings|design|robustness)\.json"
    r"|(fig\d+_\w+|pointing_error|variants|workspace_3d|pointing|comparison|robustness_tracks|convergence|chatter"
    r"|forces|legs|leg_speed)\.(png|svg))$")
#: errno values of an output that cannot be written because of the file system's state (not the
#: argument): full disk, quota, I/O error, file too large.
_OUTPUT_ERRNOS = frozenset(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EIO", "EFBIG") if hasattr(errno, n))
#: errno values of a directory the user may not write (a bad ``--out``).
_DENIED_ERRNOS = frozenset((errno.EACCES, errno.EPERM, errno.EROFS))
#: Characters of the random part of a staging directory's name (``tempfile.mkdtemp``'s).
_RANDOM_CHARS = 8
#: Bytes a path in the staging directory may add to it (the longest name a run writes, with its ``.tmp-``
#: prefix and random part while it is written: about 40); an ``--out`` that leaves less is refused.
_ROOM_FOR_FILES = 64


def _name_limits(path: str) -> tuple[int, int]:
    """``(NAME_MAX, PATH_MAX)``, bytes, of the file system of ``path`` (or its nearest existing parent);
    Linux's ``(255, 4096)`` where the system does not say."""
    p = path
    while not os.path.isdir(p) and os.path.dirname(p) != p:
        p = os.path.dirname(p)
    try:
        return int(os.pathconf(p, "PC_NAME_MAX")), int(os.pathconf(p, "PC_PATH_MAX"))
    except (OSError, ValueError, AttributeError):  # pragma: no cover - no pathconf here
        return 255, 4096


class OutputError(OSError):
    """An output could not be written (a full disk, a write error, ...).

    ``filename`` is the file or directory meant, as the user names it (never a temporary or
    staging name); ``errno`` and ``strerror`` are the operating system's.  The command line
    exits with status 74 (``EX_IOERR``) and one line naming the file.
    """

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}" if self.filename else str(self.strerror)


def output_error(exc: OSError, path: str | os.PathLike) -> OutputError:
    """``exc`` as an :class:`OutputError` about ``path``."""
    return OutputError(exc.errno, exc.strerror or str(exc), os.fspath(path))


def is_output_failure(exc: BaseException) -> bool:
    """Whether ``exc`` is a failure to write an output: an :class:`OutputError`, or an ``OSError`` of a
    full disk, a quota, an I/O error or a file too large."""
    return isinstance(exc, OutputError) or (isinstance(exc, OSError) and exc.errno in _OUTPUT_ERRNOS)


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    m = os.umask(0o022)
    os.umask(m)
    return m


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb", **kw: Any) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path`` for writing; on success it replaces ``path``.

    The file gets the usual permissions (0666 less the umask); on any failure the temporary
    file is removed and ``path`` is untouched.  A failure to write (``OSError`` without a file
    name of its own: a full disk, a write error) is raised as :class:`OutputError` naming ``path``.
    """
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=d)
    except OSError as exc:
        raise output_error(exc, path) from exc
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError) and (
                exc.filename is None or exc.filename == tmp):
            raise output_error(exc, path) from exc
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> str:
    """Write ``text`` (UTF-8, line ends as given) to ``path`` atomically; return the path."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return os.fspath(path)


def write_json(path: str | os.PathLike, obj: Any) -> str:
    """Write ``obj`` (already :func:`plain`) as indented JSON plus a newline, atomically; return the path."""
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


# ---------------------------------------------------------------------------- interrupts
#: Set when a Ctrl-C was swallowed where Python cannot raise it (a callback from C code, for
#: example llvmlite's while numba loads its cache); checked before anything is committed.
_INTERRUPTED = threading.Event()


def note_interrupt(pending: bool = True) -> None:
    """Record (or, with ``pending=False``, clear) an interrupt that could not be raised where it came."""
    if pending:
        _INTERRUPTED.set()
    else:
        _INTERRUPTED.clear()


def check_interrupt() -> None:
    """Raise ``KeyboardInterrupt`` if :func:`note_interrupt` recorded one."""
    if _INTERRUPTED.is_set():
        raise KeyboardInterrupt


# ---------------------------------------------------------------------------- the output directory
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
_renameat2_fn: Any = None


def _renameat2() -> Any:
    """libc's ``renameat2`` (Linux, glibc 2.28+), or None."""
    global _renameat2_fn
    if _renameat2_fn is None:
        fn: Any = False
        if sys.platform.startswith("linux"):
            try:
                fn = ctypes.CDLL(None, use_errno=True).renameat2
                fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
                fn.restype = ctypes.c_int
            except (OSError, AttributeError):
                fn = False
        _renameat2_fn = fn
    return _renameat2_fn or None


def exchange(a: str, b: str) -> bool:
    """Swap the paths ``a`` and ``b`` (both exist) in one atomic step; False where the system cannot."""
    fn = _renameat2()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    e = ctypes.get_errno()
    if e in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(e, os.strerror(e), b)


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold ``SIGINT`` back for the block (main thread only); deliver it afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    try:
        old = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if got:
        if old is signal.default_int_handler:
            raise KeyboardInterrupt
        if callable(old):
            old(signal.SIGINT, None)


def _stage_pid(name: str, prefix: str) -> int | None:
    m = re.match(r"(\d+)-", name[len(prefix):])
    return int(m.group(1)) if m else None


def _pid_alive(pid: int | None) -> bool:
    if pid is None or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process (EPERM): alive
        return True
    return True


def remove_stale_staging(parent: str, prefix: str, restore_to: str | None = None) -> list[str]:
    """Remove the staging directories ``parent/prefix*`` that no live run uses; return their paths.

    In use: locked by a run (``flock``), or young (below :data:`STALE_AFTER_S`) with its pid
    running (a run between making and locking it).  With ``restore_to`` (the output directory)
    missing, a previous run left under a ``-old`` name by a commit killed between its two renames
    (the fallback without ``RENAME_EXCHANGE``) is renamed back to ``restore_to`` instead.
    """
    removed: list[str] = []
    try:
        names = os.listdir(parent)
    except OSError:
        return removed
    for n in sorted(names, key=lambda n: not n.endswith("-old")):
        if not n.startswith(prefix):
            continue
        p = os.path.join(parent, n)
        try:
            if os.path.islink(p) or not os.path.isdir(p):
                continue
            fd = os.open(p, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError:
            continue
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    continue  # locked: a live run's
            try:
                young = time.time() - os.fstat(fd).st_mtime < STALE_AFTER_S
            except OSError:
                young = False
            if young and _pid_alive(_stage_pid(n, prefix)):
                continue
            if restore_to is not None and n.endswith("-old") and not os.path.lexists(restore_to):
                with contextlib.suppress(OSError):
                    os.rename(p, restore_to)
                    continue
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
        finally:
            os.close(fd)
    return removed


def _clip(text: str, n: int = 200) -> str:
    """``text`` cut to about ``n`` characters for a message (the middle elided)."""
    return text if len(text) <= n else f"{text[:n // 2]}...{text[-(n // 2):]}"


def _holds_a_run(path: str) -> bool:
    names = os.listdir(path)
    return not names or any(n in RUN_MARKERS for n in names) or all(_RUN_ENTRY.match(n) for n in names)


def _users_entries(path: str) -> list[str]:
    """The names in the output directory ``path`` that are not a run's (:data:`_RUN_ENTRY`): the user's,
    kept when the directory is replaced (sorted)."""
    return sorted(n for n in os.listdir(path) if not _RUN_ENTRY.match(n))


def _link_or_copy(src: str, dst: str) -> str:
    """``dst`` made a hard link of the file ``src`` (same inode, nothing copied), or a copy (``shutil.copy2``)
    where the file system cannot link."""
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)
    return dst


def _keep_entry(src: str, dst: str) -> None:
    """Put the user's entry ``src`` (a file, a symbolic link or a directory) at ``dst`` too, without moving or
    changing it: files are hard-linked (copied where that fails), directories rebuilt, links recreated."""
    if os.path.islink(src):
        os.symlink(os.readlink(src), dst)
    elif os.path.isdir(src):
        shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
    else:
        _link_or_copy(src, dst)


#: The input files of the run of this process, ``{absolute path: option}`` (``--design``, ``--track``, ...):
#: set by the command line's parser (:func:`set_run_inputs`); an :class:`OutputDir` that holds one is refused.
_RUN_INPUTS: dict[str, str] = {}


def set_run_inputs(inputs: Mapping[str, str]) -> None:
    """Make ``inputs`` (``{path of an input file: the option that named it}``) the input files of the run of
    this process; every :class:`OutputDir` made afterwards refuses a directory that holds one of them."""
    _RUN_INPUTS.clear()
    _RUN_INPUTS.update({os.path.abspath(os.fspath(k)): str(v) for k, v in inputs.items()})


class OutputDir:
    """The output directory of one run, replaced whole (see the module docstring).

    ``OutputDir(out)`` checks ``out``, removes staging left by killed runs and makes (and locks)
    the staging directory :attr:`stage`.  Write every output under :attr:`stage`; then
    :meth:`commit` swaps it in as ``out`` in one atomic step, or :meth:`discard` drops it and
    leaves ``out`` as it was.  As a context manager it commits on a normal exit and discards on
    an exception (an ``OSError`` about a staged file is re-raised as :class:`OutputError` naming
    the file's final path).

    Attributes
    ----------
    path : str
        The output directory, absolute (as given, symbolic links not resolved).
    stage : str
        The staging directory (next to the real output directory).

    Raises
    ------
    ValueError
        Naming ``flag``: no directory given, not a directory, a mount point, a non-empty directory
        that holds no parawrist run, a directory that cannot be made there (a parent that is a file
        or cannot be created or written, a read-only file system, a name too long), a directory that
        holds an input file of the run (``inputs`` or :func:`set_run_inputs`); from :meth:`commit`, an entry
        of the user's with the name of a file the run wrote.
    OutputError
        The staging directory cannot be made because the disk is full (or an I/O error).
    """

    def __init__(self, out: str | os.PathLike | None, flag: str = "--out",
                 inputs: Mapping[str, str] | None = None):
        if out is None or str(out) == "":
            raise ValueError(f"{flag}: an output directory is required")
        self.flag = flag
        self.path = os.path.abspath(os.fspath(out))
        self.real = os.path.realpath(self.path)  # a symbolic link: replace its target
        self.inputs = dict(_RUN_INPUTS)
        self.inputs.update({os.path.abspath(os.fspath(k)): str(v) for k, v in (inputs or {}).items()})
        #: The user's entries of the previous run's directory, kept in the new one (set by :meth:`commit`).
        self.kept: list[str] = []
        parent, name = os.path.split(self.real)
        if not name:
            raise ValueError(f"{flag}: {self.path!r} cannot be replaced (a file system root)")
        if os.path.lexists(self.real) and not os.path.isdir(self.real):
            raise ValueError(f"{flag}: {self.path!r} is not a directory")
        self._check_inputs()
        self._check_replaceable()
        self.prefix = f".{name}{STAGE_TAG}"
        self._check_length(parent, name)
        try:
            os.makedirs(parent, exist_ok=True)
        except OSError as exc:
            if exc.errno not in _OUTPUT_ERRNOS:
                raise ValueError(f"{flag}: cannot create directory {_clip(parent)!r}: {self._why(exc, parent)}") from None
            raise output_error(exc, parent) from exc
        if not os.path.isdir(parent):
            raise ValueError(f"{flag}: {parent!r} is not a directory")
        self.parent = parent
        remove_stale_staging(parent, self.prefix, restore_to=self.real)
        try:
            self.stage = tempfile.mkdtemp(prefix=f"{self.prefix}{os.getpid()}-", dir=parent)
        except OSError as exc:
            # A full disk (or an I/O error) is the file system's state: exit 74.  Anything else is the path's
            # fault (no permission, read-only, a name too long, a directory where nothing can be made such as
            # /proc): a bad --out, refused before any work is done.
            if exc.errno in _OUTPUT_ERRNOS:
                raise output_error(exc, self.path) from exc
            raise ValueError(f"{flag}: cannot create {_clip(self.path)!r} (the run is staged in {_clip(parent)!r} "
                             f"and moved there): {self._why(exc, parent)}") from None
        self._fd: int | None = None
        try:
            self._fd = os.open(self.stage, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            if fcntl is not None:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # pragma: no cover - a fresh directory nobody else has locked
            pass
        self.done = False

    def _check_length(self, parent: str, name: str) -> None:
        """Refuse (``ValueError`` naming the flag) a path with a name longer than its file system takes, or
        too long for the staging directory (``.NAME.parawrist-<pid>-<random>``) and the files of a run in
        it; checked before anything is made, so a refused ``--out`` leaves no directories behind."""
        name_max, path_max = _name_limits(parent)
        for part in self.real.split(os.sep):
            if len(os.fsencode(part)) > name_max:
                raise ValueError(f"{self.flag}: the name {_clip(part)!r} in {_clip(self.path)!r} is too long "
                                 f"({len(os.fsencode(part))} bytes; the file system takes at most {name_max})")
        stage = os.fsencode(f"{self.prefix}{os.getpid()}-{'x' * _RANDOM_CHARS}")
        if len(stage) > name_max:
            raise ValueError(f"{self.flag}: the name {_clip(name)!r} is too long ({len(os.fsencode(name))} bytes): "
                             f"the run is staged next to it under a name {len(stage) - len(os.fsencode(name))} "
                             f"bytes longer, and the file system takes names of at most {name_max} bytes")
        if len(os.fsencode(parent)) + 1 + len(stage) + 1 + _ROOM_FOR_FILES >= path_max:
            raise ValueError(f"{self.flag}: the path {_clip(self.path)!r} is too long "
                             f"({len(os.fsencode(self.path))} bytes): the files of the run would pass the "
                             f"system's limit of {path_max} bytes for a path")

    @staticmethod
    def _why(exc: OSError, parent: str) -> str:
        """Why a directory cannot be made in ``parent``, in words (the system's, with the usual cause)."""
        why = exc.strerror or str(exc)
        if exc.errno == errno.EROFS:
            return f"{why} (a read-only file system)"
        if exc.errno in (errno.EACCES, errno.EPERM):
            return f"{why} (no permission to create a directory there)"
        if exc.errno in (errno.ENOTDIR, errno.EEXIST):
            return f"{why} (a part of the path is a file, not a directory)"
        if exc.errno == errno.ENOENT and os.path.isdir(parent):
            return f"{why} (nothing can be created in {parent!r})"
        return why

    # ------------------------------------------------------------------ names
    def _check_inputs(self) -> None:
        """Refuse (``ValueError`` naming the flag) an output directory that holds, at any depth, an input file
        of the run: replacing the directory must never touch what the run reads."""
        for path, option in sorted(self.inputs.items()):
            real = os.path.realpath(path)
            if real == self.real or real.startswith(self.real.rstrip(os.sep) + os.sep):
                raise ValueError(f"{self.flag}: {self.path!r} holds {path!r}, the {option} file of this run; the run "
                                 f"replaces its output directory, so give one that holds none of its inputs")

    def _check_replaceable(self) -> None:
        if not os.path.isdir(self.real):
            return
        if os.path.ismount(self.real):
            raise ValueError(f"{self.flag}: {self.path!r} is a mount point; the run replaces its directory "
                             "whole, so give a directory inside it")
        try:
            ok = _holds_a_run(self.real)
        except OSError as exc:
            raise ValueError(f"{self.flag}: cannot read directory {self.path!r}: {exc.strerror or exc}") from None
        if not ok:
            raise ValueError(f"{self.flag}: {self.path!r} is not empty and holds no parawrist run (none of "
                             f"{', '.join(RUN_MARKERS)}); the run replaces the directory whole, so give a "
                             "new or empty directory")

    def final(self, staged: str | os.PathLike) -> str:
        """The path a staged file will have in the output directory."""
        return os.path.join(self.path, self.relative(staged))

    def relative(self, staged: str | os.PathLike) -> str:
        """The name of a staged file relative to the output directory (``/``-separated)."""
        return os.path.relpath(os.fspath(staged), self.stage).replace(os.sep, "/")

    def named(self, exc: OSError) -> OSError:
        """``exc`` with a staged file name replaced by its final path (an :class:`OutputError` for write
        failures)."""
        fn = exc.filename
        if isinstance(fn, str) and (fn == self.stage or fn.startswith(self.stage + os.sep)):
            fn = self.path if fn == self.stage else self.final(fn)
            if isinstance(exc, OutputError) or is_output_failure(exc) or exc.errno in _DENIED_ERRNOS:
                return OutputError(exc.errno, exc.strerror or str(exc), fn)
            e = OSError(exc.errno, exc.strerror or str(exc), fn)
            return e
        return exc

    # ------------------------------------------------------------------ commit / discard
    def _unlock(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None

    def commit(self) -> None:
        """Swap the staging directory in as the output directory (atomically); remove the old run."""
        if self.done:
            return
        old = None
        with _sigint_held():
            try:
                check_interrupt()
                self._check_replaceable()
                try:
                    mode = stat.S_IMODE(os.stat(self.real).st_mode)
                except FileNotFoundError:
                    mode = 0o777 & ~_umask()
                os.chmod(self.stage, mode)  # mkdtemp makes 0700
                if os.path.isdir(self.real):
                    self._keep_users_entries()
                    if exchange(self.stage, self.real):
                        old = self.stage  # the staging name now holds the previous run
                    else:
                        old = self.stage + "-old"
                        os.rename(self.real, old)
                        try:
                            os.rename(self.stage, self.real)
                        except OSError:
                            os.rename(old, self.real)  # put the old run back
                            raise
                else:
                    os.rename(self.stage, self.real)
            except OSError as exc:
                self.discard()
                raise output_error(exc, self.path) from exc
            except BaseException:
                self.discard()
                raise
            self.done = True
            self._unlock()
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)

    def _keep_users_entries(self) -> None:
        """Put the previous run's entries that are not a run's (:func:`_users_entries`: a ``notes.txt``, a
        folder of the user's ...) into the staging directory as well, hard-linked (nothing is moved: a kill
        at any instant leaves them in the output directory); ``ValueError`` naming the flag when the run
        wrote a file of the same name."""
        self.kept = _users_entries(self.real)
        for n in self.kept:
            dst = os.path.join(self.stage, n)
            if os.path.lexists(dst):
                raise ValueError(f"{self.flag}: {self.path!r} holds {n!r}, which is not a file of a parawrist run, "
                                 "and this run writes a file of that name; move it away or give another directory")
            _keep_entry(os.path.join(self.real, n), dst)

    def discard(self) -> None:
        """Drop the staging directory; the output directory stays as it was."""
        if self.done:
            return
        self.done = True
        self._unlock()
        shutil.rmtree(self.stage, ignore_errors=True)

    def __enter__(self) -> OutputDir:
        return self

    def __exit__(self, et: Any, ev: Any, tb: Any) -> None:
        if et is None:
            self.commit()
            return
        self.discard()
        if isinstance(ev, OSError):
            named = self.named(ev)
            if named is not ev:
                raise named from ev


# ---------------------------------------------------------------------------- JSON values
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


# ---------------------------------------------------------------------------- number tables (CSV)
def read_number_csv(path: str | os.PathLike, where: str, *, columns: tuple[str, ...], required: tuple[str, ...],
                    min_rows: int, columns_hint: str, empty_hint: str, rows_hint: str, increasing: str | None = "t"
                    ) -> tuple[dict[str, np.ndarray], list[int]]:
    """A CSV table of numbers with a header row naming its columns (any order, case-insensitive): the
    values of each named column ``(n,)`` float64 and the file row of each data row.

    Rows are numbered as in a spreadsheet (the header is row 1; blank lines count but are skipped); a
    UTF-8 byte-order mark is ignored.  Every cell must be a finite number; ``increasing`` names a column
    that must strictly increase.  ``ValueError`` ``"{where}: row N ..."`` for a file that cannot be read
    or is not text, an empty file (``empty_hint`` says what is expected), an unknown (``columns_hint`` says
    which are known), repeated or missing column, fewer than ``min_rows`` rows (``rows_hint`` says why), a missing or extra cell, a cell that
    is not a number or not finite, a value of ``increasing`` not after the previous row's.
    """
    import csv

    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            rows = [(i + 1, r) for i, r in enumerate(csv.reader(fh))]
    except OSError as e:
        raise ValueError(f"{where}: cannot be read ({e.strerror or e})") from None
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{where}: not a text CSV file ({e})") from None
    rows = [(i, [c.strip() for c in r]) for i, r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{where}: empty file; expected {empty_hint}")
    hrow, header = rows[0]
    cols: dict[str, int] = {}
    for j, h in enumerate(header):
        key = h.lower()
        if key not in columns:
            raise ValueError(f"{where}: row {hrow}: unknown column {h!r}; {columns_hint}")
        if key in cols:
            raise ValueError(f"{where}: row {hrow}: column {h!r} appears twice")
        cols[key] = j
    missing = [c for c in required if c not in cols]
    if missing:
        raise ValueError(f"{where}: row {hrow}: missing column {', '.join(missing)} (the header must name "
                         f"{', '.join(required)})")
    data = rows[1:]
    if len(data) < min_rows:
        raise ValueError(f"{where}: {'no rows' if not data else 'only one row'} after the header; {rows_hint}")
    names = list(cols)
    out = np.empty((len(data), len(names)))
    inc = names.index(increasing) if increasing in cols else None
    for k, (i, r) in enumerate(data):
        if len(r) > len(header):
            raise ValueError(f"{where}: row {i}: {len(r)} cells, the header has {len(header)}")
        for m, c in enumerate(names):
            j = cols[c]
            cell = r[j] if j < len(r) else ""
            if cell == "":
                raise ValueError(f"{where}: row {i}: missing column {c} (empty cell)")
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(f"{where}: row {i}, column {c}: not a number: {cell!r}") from None
            if not math.isfinite(v):
                raise ValueError(f"{where}: row {i}, column {c}: not finite: {cell!r}")
            out[k, m] = v
        if inc is not None and k > 0 and not out[k, inc] > out[k - 1, inc]:
            raise ValueError(f"{where}: row {i}: {increasing} = {out[k, inc]:g} s is not after the previous row's "
                             f"{out[k - 1, inc]:g} s (times must strictly increase)")
    return {c: out[:, m] for m, c in enumerate(names)}, [i for i, _ in data]
