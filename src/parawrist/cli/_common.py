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
import difflib
import json
import math
import os
import pathlib
import re
import sys
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NoReturn, TextIO, TypeVar

import numpy as np

from .. import _io
from .._io import set_run_inputs
from ..errors import DesignFileError

if TYPE_CHECKING:  # imported where used: `parawrist --version` loads no design (and no numba)
    from ..design import Design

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

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        """argparse's, and the input files of the run noted for ``--out`` (:func:`run_inputs`,
        :func:`parawrist._io.set_run_inputs`): the outermost parse starts afresh, each (sub)parser adds
        the files its options name."""
        global _PARSE_DEPTH
        if _PARSE_DEPTH == 0:
            set_run_inputs({})
        _PARSE_DEPTH += 1
        try:
            ns, extras = super().parse_known_args(args, namespace)
        finally:
            _PARSE_DEPTH -= 1
        set_run_inputs({**_io_inputs(), **run_inputs(self, ns)})
        return ns, extras

    def parse_args(self, args: Any = None, namespace: Any = None) -> Any:
        """Parse ``args``; a word nobody took is a :class:`UsageError` that names it and the nearest
        option (:meth:`unrecognized`)."""
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            self.error(self.unrecognized(extras))
        return ns

    def option_strings(self) -> list[str]:
        """Every option string of this parser (``--help`` included), in the order they were added."""
        return [s for action in self._actions for s in action.option_strings]

    def unrecognized(self, extras: list[str]) -> str:
        """``unrecognized argument --varaints (did you mean --variants?)``: each word of ``extras``,
        an option with the nearest of this parser's options (:func:`suggest`).  When some are options,
        only those are named (the words after an unknown option are its values)."""
        opts = self.option_strings()
        named = [w for w in extras if w.startswith("-") and not self._negative_number_matcher.match(w)]
        words = []
        for word in named or extras:
            near = suggest(word.split("=", 1)[0], opts) if word.startswith("-") else None
            words.append(f"{word} (did you mean {near}?)" if near else word)
        return f"unrecognized argument{'s' if len(words) > 1 else ''} {', '.join(words)}"

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        """argparse's check of ``choices``, with the nearest choice suggested."""
        if action.choices is not None and value not in action.choices:
            names = [str(c) for c in action.choices]
            near = suggest(str(value), names)
            hint = f"did you mean {near!r}? " if near else ""
            raise argparse.ArgumentError(action, f"invalid choice: {value!r} ({hint}choose from "
                                                 f"{', '.join(map(repr, names))})")


#: Nesting of :meth:`Parser.parse_known_args` calls (the top-level parser calls its subcommand's).
_PARSE_DEPTH = 0
#: Options whose values are written, not read: never inputs of the run.
OUTPUT_DESTS = frozenset({"out"})


def _io_inputs() -> dict[str, str]:
    return dict(_io._RUN_INPUTS)


def run_inputs(parser: argparse.ArgumentParser, ns: Any) -> dict[str, str]:
    """``{path: option}`` of the input files a parsed command line names: every value of one of
    ``parser``'s options (but ``--out``, :data:`OUTPUT_DESTS`) that is an existing regular file
    (``--design FILE.json``, ``--track FILE.csv``, ``--legs-csv FILE`` ...)."""
    found: dict[str, str] = {}
    for action in parser._actions:
        if not action.option_strings or action.dest in OUTPUT_DESTS:
            continue
        value = getattr(ns, action.dest, None)
        for v in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(v, (str, os.PathLike)) and str(v) and os.path.isfile(v):
                found[os.path.abspath(os.fspath(v))] = max(action.option_strings, key=len)
    return found


class SubcommandParser(Parser):
    """The parser of one subcommand: a word it does not know is an error of *this* command
    (``parawrist sentry: error: unrecognized argument --varaints (did you mean --variants?)``),
    not left to the top-level parser, which knows neither the command nor its options."""

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(self.unrecognized(extras))
        return ns, extras


#: How alike a word and an option must be to be suggested (:func:`difflib.get_close_matches`'s
#: ratio; 0.6 is difflib's own default: ``--varaints``/``--variants`` 0.9, ``--step``/``--seed`` 0.5).
SUGGEST_CUTOFF = 0.6


def suggest(word: str, candidates: list[str]) -> str | None:
    """The candidate nearest to ``word`` (:func:`difflib.get_close_matches`, ratio >=
    :data:`SUGGEST_CUTOFF`), or None."""
    near = difflib.get_close_matches(word, candidates, n=1, cutoff=SUGGEST_CUTOFF)
    return near[0] if near else None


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
    from ..design import Design

    names = Design.preset_names()
    p.add_argument("--design", default=default, metavar="NAME|FILE.json",
                   help=help or f"design: a preset, one of {', '.join(names)} (default {default}), or the path of a "
                                "design file (JSON of Design fields, docs/conventions.md)")


def load_design(value: str, option: str = "--design") -> Design:
    """The design of a ``--design`` value: a preset name, else the path of a design file
    (:meth:`Design.from_json`); ``ValueError`` naming ``option`` for neither, or a bad file."""
    from ..design import Design

    if value in Design.preset_names():
        return Design.preset(value)
    if os.path.exists(value) or value.lower().endswith(".json"):
        # a path, also one that starts like JSON text ("[site].json"), which from_json reads as text
        source: str | os.PathLike = pathlib.PurePath(value) if value.lstrip()[:1] in ("{", "[") else value
        try:
            return Design.from_json(source)
        except DesignFileError as exc:
            raise ValueError(f"{option}: {exc}") from None
    near = suggest(value, list(Design.preset_names()))
    hint = f"; did you mean {near!r}?" if near else ""
    raise ValueError(f"{option}: {value!r} is neither a design preset ({', '.join(Design.preset_names())}) nor a "
                     f"design file{hint}")


def add_out(p: argparse.ArgumentParser, help: str) -> None:
    """``--out DIR`` (required)."""
    p.add_argument("--out", required=True, metavar="DIR", help=help)


def add_progress(p: argparse.ArgumentParser, help: str) -> None:
    """``--progress`` / ``--no-progress`` (default None: when stderr is a terminal, :func:`show_progress`)."""
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help=help)


class ProgressBar:
    """Progress of long work on stderr, the same in every command.

    On a terminal: one line rewritten in place, ``label [#######.......]  47%  12/27 unit  info  8 s``,
    redrawn every ``tick`` s by a background thread even when no step has finished yet (the first
    run compiles the kernels for ~20 s: the clock runs meanwhile), ended by a newline at
    :meth:`close` (or when ``done == total``).  Elsewhere (a log file, CI): one plain line at the
    start and at every 25 %.  Call it as ``bar(done, total, *info)``; ``info`` is formatted by
    ``describe(*info)`` (default: the values joined by spaces).  Use as a context manager.
    """

    def __init__(self, label: str, *, unit: str = "", stream: TextIO | None = None, tick: float = 0.5,
                 describe: Callable[..., str] | None = None):
        self.label, self.unit = label, unit
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.describe = describe
        self.tick = tick
        self.t0 = time.monotonic()
        self.state: tuple[int, int, str] | None = None
        self.last_quarter = -1
        self.lock = threading.Lock()
        self.closed = threading.Event()
        self.thread: threading.Thread | None = None
        if self.tty:
            self.thread = threading.Thread(target=self._heartbeat, daemon=True)
            self.thread.start()
        else:
            self._write(f"{self.label}: started\n")

    def _heartbeat(self) -> None:
        while not self.closed.wait(self.tick):
            with self.lock:
                if not self.closed.is_set():
                    self._draw()

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # stderr gone: progress is not worth failing for
            self.closed.set()

    def _line(self) -> str:
        el = time.monotonic() - self.t0
        if self.state is None:
            return f"{self.label}: starting (the first run compiles the kernels) {el:4.0f} s"
        done, total, info = self.state
        frac = done / total if total > 0 else 1.0
        n = int(round(24 * min(max(frac, 0.0), 1.0)))
        unit = f" {self.unit}" if self.unit else ""
        return (f"{self.label} [{'#' * n}{'.' * (24 - n)}] {100 * frac:4.0f}%  {done}/{total}{unit}"
                + (f"  {info}" if info else "") + f"  {el:4.0f} s")

    def _draw(self) -> None:
        self._write("\r\033[K" + self._line())

    def __call__(self, done: int, total: int, *info: Any) -> None:
        text = self.describe(*info) if self.describe is not None else " ".join(
            f"{x:.6g}" if isinstance(x, float) else str(x) for x in info)
        with self.lock:
            self.state = (int(done), int(total), text)
            if self.tty:
                self._draw()
            else:
                q = int(4 * done / total) if total > 0 else 4
                if q > self.last_quarter:
                    self.last_quarter = q
                    self._write(self._line() + "\n")
        if total > 0 and done >= total:
            self.close()

    def close(self) -> None:
        """End the line (idempotent)."""
        with self.lock:
            if self.closed.is_set():
                return
            self.closed.set()
            if self.tty:
                self._draw()
                self._write("\n")
            elif self.state is None or self.last_quarter < 4:
                self._write(f"{self.label}: done in {time.monotonic() - self.t0:.1f} s\n")

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def check_int(flag: str, v: Any, lo: int, hi: int | None = None) -> None:
    """``v`` is an integer in ``[lo, hi)`` (``>= lo`` without ``hi``); else ``ValueError`` naming ``flag``."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo or (hi is not None and v >= hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi})"
        raise ValueError(f"{flag}: must be an integer {rng}, got {v!r}")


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
