"""What every ``parawrist`` command shares: the parser, the shared options, typed options, errors.

A bad argument (argparse error, unknown preset, wrong count of numbers, a non-finite number, or
a ``ValueError`` / :class:`parawrist.ParawristError` from the library) exits with status 2 and
one line on stderr -- a JSON object ``{"error": ...}`` when ``--json`` is given -- and nothing
on stdout (:func:`fail`).  The other exit statuses are :data:`EXIT_IO`, :data:`EXIT_INTERRUPTED`
and :data:`EXIT_BROKEN_PIPE`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import sys
from typing import Any, NoReturn, TypeVar

from ..design import Design
from ..errors import DesignFileError

PROG = "parawrist"
#: Exit status of a bad argument.
EXIT_USAGE = 2
#: Exit status of an output that could not be written (a full disk, a write error on a file or on
#: stdout): ``EX_IOERR`` of sysexits.h; one line on stderr names the file, or "stdout".
EXIT_IO = 74
#: Exit status after Ctrl-C (SIGINT), as a shell reports a process ended by SIGINT (128 + 2).
EXIT_INTERRUPTED = 130
#: Exit status when the reader of stdout (or stderr) went away (``... | head``): 128 + SIGPIPE, as a
#: shell reports ``yes | head``; nothing more is printed.
EXIT_BROKEN_PIPE = 141
#: The design preset of every command that takes ``--design``.
DEFAULT_DESIGN = "paper-optimized"

T = TypeVar("T")


class UsageError(Exception):
    """A bad command line; ``prog`` is the (sub)command and ``message`` says what is wrong."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog
        self.message = message


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting."""

    # Numbers such as -1e-3, -.5 or -inf are values, not options (argparse's own pattern
    # only knows -12 and -1.5).
    _NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)

    def __init__(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self._NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:  # noqa: D401 - argparse API
        raise UsageError(self.prog, message)


# ---------------------------------------------------------------------------- argument types
def finite(text: str) -> float:
    """argparse type: a finite float."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def integer(text: str) -> int:
    """argparse type: an integer."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


# ---------------------------------------------------------------------------- shared options
def add_json(p: argparse.ArgumentParser) -> None:
    """``--json`` on a subcommand (also accepted before it: ``parawrist --json CMD``)."""
    # SUPPRESS: a subcommand's default must not overwrite ``parawrist --json CMD``.
    p.add_argument("--json", action="store_true", default=argparse.SUPPRESS,
                   help="print one JSON object on stdout")


def add_design(p: argparse.ArgumentParser, *, help: str | None = None, default: str | None = DEFAULT_DESIGN) -> None:
    """``--design NAME|FILE.json``: a preset (default :data:`DEFAULT_DESIGN`) or a design file; the
    command reads it with :func:`load_design` (a ``ValueError`` naming ``--design``)."""
    names = Design.preset_names()
    p.add_argument("--design", default=default, metavar="NAME|FILE.json",
                   help=help or f"design: a preset, one of {', '.join(names)} (default {default}), or the path of a "
                                "design file (JSON of Design fields, docs/conventions.md)")


def load_design(value: str, option: str = "--design") -> Design:
    """The design of a ``--design`` value: a preset name, else the path of a design file
    (:meth:`Design.from_json`); ``ValueError`` naming ``option`` for neither, or a bad file."""
    if value in Design.preset_names():
        return Design.preset(value)
    if os.path.exists(value) or value.lower().endswith(".json"):
        try:
            return Design.from_json(value)
        except DesignFileError as exc:
            raise ValueError(f"{option}: {exc}") from None
    raise ValueError(f"{option}: {value!r} is neither a design preset ({', '.join(Design.preset_names())}) nor a "
                     "design file")


def add_out(p: argparse.ArgumentParser, help: str) -> None:
    """``--out DIR`` (required)."""
    p.add_argument("--out", required=True, metavar="DIR", help=help)


def add_progress(p: argparse.ArgumentParser, help: str) -> None:
    """``--progress`` / ``--no-progress`` (default None: when stderr is a terminal, :func:`show_progress`)."""
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help=help)


def show_progress(flag: bool | None) -> bool:
    """Whether to print progress: ``flag``, or when it is None whether stderr is a terminal."""
    return bool(getattr(sys.stderr, "isatty", lambda: False)()) if flag is None else bool(flag)


def options(cls: type[T], args: Any) -> T:
    """The options dataclass ``cls`` from a parsed namespace (fields it lacks keep their defaults)."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    return cls(**{k: v for k, v in vars(args).items() if k in names})


# ---------------------------------------------------------------------------- errors
def one_line(msg: str) -> str:
    """``msg`` on one line (whitespace runs collapsed); "error" when empty."""
    return " ".join(str(msg).split()) or "error"


def fail(prog: str, msg: str, as_json: bool, status: int = EXIT_USAGE) -> int:
    """Report an error: one line on stderr (a JSON object with ``as_json``); return ``status``
    (default :data:`EXIT_USAGE`, a bad argument).  A stderr nobody reads is not an error."""
    msg = one_line(msg)
    line = json.dumps({"error": f"{prog}: {msg}"}) if as_json else f"{prog}: error: {msg}"
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr closed or broken: nothing more can be said
        silence(sys.stderr)
    return status


def silence(stream: Any) -> None:
    """Point ``stream``'s file descriptor at the null device (so that nothing still buffered for a
    broken or full stream fails again when Python exits); streams without one are left alone."""
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        return
    try:
        null = os.open(os.devnull, os.O_WRONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.dup2(null, fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(null)
