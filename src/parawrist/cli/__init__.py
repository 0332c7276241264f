"""The ``parawrist`` command: a thin shell over the library, on top of every other package.

Each subcommand parses its arguments, calls library functions and prints the result.  With
``--json`` it prints exactly one JSON object on stdout; without, a short human-readable form.
Degrees appear only here, and every flag or key that holds degrees says so (``_deg``);
lengths are metres.  In the JSON, a key whose value is not SI says its unit (``_deg``, ``_mm``,
``_mrad``, ``_s`` ...), and so does an angle in radians (``_rad``; ``_rad3``, ``_sr`` for measures of
angles), every output also holding degrees; ``tests/test_cli_units.py`` lists the suffixes and the
keys that go without one.

Exit statuses (every failure prints one line on stderr -- a JSON object ``{"error": ...}`` when
``--json`` is given -- and nothing on stdout; never a traceback):

* 0: done.
* 2: a bad argument (argparse error, unknown preset, wrong count of numbers, a non-finite number,
  a bad ``--design`` file, an ``--out`` that is not a directory or cannot be made where it is named
  -- a parent that is a file, a read-only file system, no permission, a name too long, ``/proc/x``;
  refused before any work --, or a ``ValueError`` / :class:`parawrist.ParawristError` from the library).
* 74 (``EX_IOERR``): an output could not be written -- a full disk or a write error on a file
  (the line names the file, as it would be in ``--out DIR``) or on stdout (the line says
  "stdout").  ``--out DIR`` is then left as it was (:class:`parawrist._io.OutputDir`).
* 130: interrupted (Ctrl-C, SIGINT), also while the command starts (imports numba, NumPy, SciPy);
  ``--out DIR`` is left as it was and no staging remains.
* 141 (128 + SIGPIPE, as a shell reports ``yes | head``): the reader of stdout went away
  (``parawrist --json demo | head -c 10``); nothing more is printed.

The commands that write ``--out DIR`` replace it whole, atomically (:mod:`parawrist._io`); the
JSON files in it name files relative to ``DIR`` and hold no wall times (those go to
``timings.json``), so identical runs write identical bytes.  The printed JSON keeps absolute paths
in ``files``.

Modules: :mod:`._common` (parser, shared options ``--json`` / ``--design`` / ``--out`` /
``--progress``, typed options, the error path), :mod:`.kinematics` (``ik``, ``fk``,
``jacobian``, ``aim``, ``demo``), :mod:`.tools` (``feasible``, ``fk-track``, ``mjcf``), :mod:`.workspace`, :mod:`.optimize`, :mod:`.sentry`.  Every
command function returns ``(json_object, human_lines)``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import signal
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from .. import __version__, _end_startup
from ..errors import ParawristError
from ._common import (
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_IO,
    EXIT_USAGE,
    PROG,
    Parser,
    SubcommandParser,
    UsageError,
    fail,
    silence,
)

__all__ = ["main", "build_parser", "UsageError", "EXIT_USAGE", "EXIT_IO", "EXIT_INTERRUPTED", "EXIT_BROKEN_PIPE"]


#: The top-level help's one line: the whole toolkit.
DESCRIPTION = ("The 3-SPS-1S parallel wrist as a sentry's pointing device: kinematics, workspace, design "
               "optimisation, dynamics, control and the sentry study (SI units; degrees labelled _deg).")


#: The commands, in the order of the top-level help: name -> (the module of :mod:`parawrist.cli` that
#: defines it, its one line of help).  A run imports only its command's module (the others are heavy:
#: NumPy, numba, SciPy ...); the other commands get a parser of their line of help only, so that the
#: top-level help and the "invalid choice" errors are the same as the full parser's
#: (``tests/test_startup.py`` checks the lines against the modules').
COMMANDS: dict[str, tuple[str, str]] = {
    "ik": ("kinematics", "inverse kinematics: leg lengths (m) of an orientation"),
    "fk": ("kinematics", "forward kinematics: orientation of leg lengths (local, or all modes)"),
    "jacobian": ("kinematics", "velocity Jacobian d_dot = J w at an orientation"),
    "aim": ("kinematics", "Euler angles that aim the barrel at a ground target (paper §9.2)"),
    "demo": ("kinematics", "kinematics demonstration: Fig. 2 modes, Tab. 2 aim angles, FK round trip"),
    "feasible": ("tools", "feasibility of an orientation (stroke, joint angles, collisions) and margins"),
    "fk-track": ("tools", "follow a leg-sensor CSV (d1,d2,d3 per row, m) by forward kinematics"),
    "mjcf": ("tools", "export the MuJoCo model (MJCF XML) of a design"),
    "workspace": ("workspace", "workspace map, metrics and figures of a design (paper §5, Fig. 4)"),
    "optimize": ("optimize", "optimise the design: the paper's GA on Eq. 3, or NSGA-II (coverage, dexterity, size)"),
    "sentry": ("sentry", "sentry study: every controller aiming at the Tab. 2 intruder (paper §9)"),
}

#: The function of each module that adds its commands' parsers.
_ADDERS = {"kinematics": "add_parsers", "tools": "add_parsers", "workspace": "add_parser",
           "optimize": "add_parser", "sentry": "add_parser"}


def command_of(argv: Sequence[str]) -> str | None:
    """The command word of ``argv`` (the first word that is not an option: the top-level options take
    no value), or None."""
    for a in argv:
        if a == "--":
            return None
        if not a.startswith("-"):
            return a
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``parawrist`` command.

    Without ``argv``, the full parser (every command's module imported); with it, the parser for that
    command line: only the module of its command (:func:`command_of`) is imported, and each other
    command has a parser of its help line only (it parses the same, as it is never chosen)."""
    ap = Parser(prog=PROG, description=DESCRIPTION)
    ap.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    ap.add_argument("--json", action="store_true", default=False, help="print one JSON object on stdout")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=SubcommandParser)
    wanted = None if argv is None else COMMANDS.get(command_of(argv) or "", ("", ""))[0]
    done: set[str] = set()
    for name, (module, help_line) in COMMANDS.items():
        if wanted is None or module == wanted:
            if module not in done:
                done.add(module)
                mod = importlib.import_module(f".{module}", __name__)
                getattr(mod, _ADDERS[module])(sub)
        else:
            sub.add_parser(name, help=help_line)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``parawrist`` command; return the exit status (0 ok, 2 bad argument, 74 output not
    written, 130 interrupted, 141 stdout closed by its reader).

    Called without ``argv`` it is the program (``parawrist``, ``python -m parawrist``): it also
    catches a Ctrl-C that C code swallowed (:func:`_program_hooks`) and ignores Ctrl-C once it is
    done (while Python exits).  A Ctrl-C before it runs (while ``import parawrist`` loads numba,
    NumPy, SciPy) also exits 130 with the one line: ``parawrist/__init__.py`` sets a handler for it when
    the command starts, which :func:`_main` hands back to Python.
    """
    if argv is not None:
        return _main(list(argv))
    try:
        with _program_hooks():
            status = _main(sys.argv[1:])
            _ignore_sigint()  # done: a Ctrl-C now must not turn into a signal death
    except KeyboardInterrupt:  # one that came between _main's return and the line above
        _ignore_sigint()
        status = fail(PROG, "interrupted", "--json" in sys.argv[1:], EXIT_INTERRUPTED)
    if status == EXIT_INTERRUPTED:
        _exit_now(status)
    return status


def _exit_now(status: int) -> NoReturn:
    """Exit at once with ``status`` after an interrupt (stdout and stderr flushed).  CPython (3.11) marks a
    KeyboardInterrupt that left any ``exec`` of a string (dataclasses, numba and matplotlib build code
    that way while they import) as unhandled, even when the command caught it, and then ends the process
    by SIGINT at exit (status -2, measured at 0.5-1.0 s into `workspace`); its finalisation after an
    interrupted llvmlite load can also abort (-6).  The run has cleaned up after itself by now."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(status)


def _ignore_sigint() -> None:
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _program_hooks() -> Iterator[None]:
    """A KeyboardInterrupt raised inside a callback from C code (llvmlite's, while numba loads its cache)
    is swallowed by ctypes and printed as "Exception ignored ..."; record it instead, silently, so
    that the run stops before it commits anything (:func:`parawrist._io.check_interrupt`)."""
    previous = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            from .._io import note_interrupt  # loaded by then: it is what llvmlite's callers import

            note_interrupt()
        else:
            previous(unraisable)

    io = sys.modules.get("parawrist._io")  # not imported yet by `parawrist --version`: nothing to reset
    if io is not None:
        io.note_interrupt(False)
    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous


def _main(argv: list[str]) -> int:
    want_json = "--json" in argv
    prog = PROG
    try:
        if "--progress" in argv:  # say what numba compiles (the first run), while the command's modules load
            from .._core.jit import report_compiles

            report_compiles(sys.stderr)
        parser = build_parser(argv)
        try:
            args = parser.parse_args(argv)
        except UsageError as exc:
            return fail(exc.prog, exc.message, want_json)
        except SystemExit as exc:  # --help / --version
            code = exc.code if isinstance(exc.code, int) else 0
            return _flush_stdout(prog, want_json, code)
        as_json = want_json = bool(args.json)
        prog = f"{PROG} {args.command}"
        import numpy as np  # loaded by every command's module by now

        from .._io import check_interrupt, is_output_failure, plain

        # Ctrl-C is a KeyboardInterrupt from here on (caught below). Not before: the command's modules
        # (numba, llvmlite, SciPy) load above, lazily, and a KeyboardInterrupt raised inside their imports
        # can leave the interpreter to die of the signal at exit (-2, measured on `workspace` at 0.5 s);
        # until here the start-up guard exits 130 at once with the one line.
        _end_startup()
        try:
            # one line on stderr on failure, so numerical warnings are not printed (the library raises instead)
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                out, lines = args.func(args)
            check_interrupt()  # a Ctrl-C swallowed on the way: nothing is printed
            text = json.dumps(plain(out), allow_nan=False) if as_json else "\n".join(lines)
        except BrokenPipeError:  # progress on a stderr whose reader went away
            raise
        except (ValueError, TypeError, ParawristError, np.linalg.LinAlgError) as exc:
            return fail(prog, str(exc), as_json)
        except OSError as exc:
            status = EXIT_IO if is_output_failure(exc) else EXIT_USAGE
            return fail(prog, f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "), as_json, status)
        try:
            sys.stdout.write(text + "\n")
        except BrokenPipeError:
            raise
        except OSError as exc:
            silence(sys.stdout)
            return fail(prog, f"stdout: {exc.strerror or exc}", as_json, EXIT_IO)
        return _flush_stdout(prog, as_json, 0)
    except KeyboardInterrupt:
        return fail(prog, "interrupted", want_json, EXIT_INTERRUPTED)
    except BrokenPipeError:
        silence(sys.stdout)
        silence(sys.stderr)
        return EXIT_BROKEN_PIPE
    except Exception as exc:
        if _from_interrupt(exc):  # a Ctrl-C that an import wrapped (Python 3.11: matplotlib's
            return fail(prog, "interrupted", want_json, EXIT_INTERRUPTED)  # __set_name__ -> RuntimeError)
        raise


def _from_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` was raised because of a KeyboardInterrupt (in its chain of causes and contexts)."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def _flush_stdout(prog: str, as_json: bool, status: int) -> int:
    """Flush stdout now (not at exit, where a failure could only be a traceback); return ``status``,
    or the status of the failure."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        silence(sys.stdout)
        return fail(prog, f"stdout: {exc.strerror or exc}", as_json, EXIT_IO)
    except ValueError:  # stdout closed
        pass
    return status
