"""The ``parawrist`` command: a thin shell over the library, on top of every other package.

Each subcommand parses its arguments, calls library functions and prints the result.  With
``--json`` it prints exactly one JSON object on stdout; without, a short human-readable form.
Degrees appear only here, and every flag or key that holds degrees says so (``_deg``);
lengths are metres.

A bad argument (argparse error, unknown preset, wrong count of numbers, a non-finite number, or
a ``ValueError`` / :class:`parawrist.ParawristError` from the library) exits with status 2 and
one line on stderr -- a JSON object ``{"error": ...}`` when ``--json`` is given -- and nothing
on stdout.

Modules: :mod:`._common` (parser, shared options ``--json`` / ``--design`` / ``--out`` /
``--progress``, typed options, the error path), :mod:`.kinematics` (``ik``, ``fk``,
``jacobian``, ``aim``, ``demo``), :mod:`.workspace`, :mod:`.optimize`, :mod:`.sentry`.  Every
command function returns ``(json_object, human_lines)``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence

import numpy as np

from .. import __version__
from .._io import plain
from ..errors import ParawristError
from . import kinematics, optimize, sentry, workspace
from ._common import PROG, Parser, UsageError, fail

__all__ = ["main", "build_parser", "UsageError"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``parawrist`` command."""
    ap = Parser(prog=PROG, description="Kinematics of the 3-SPS-1S parallel wrist (SI units; degrees labelled _deg).")
    ap.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    ap.add_argument("--json", action="store_true", default=False, help="print one JSON object on stdout")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    kinematics.add_parsers(sub)
    workspace.add_parser(sub)
    optimize.add_parser(sub)
    sentry.add_parser(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``parawrist`` command; return the exit status (0 ok, 2 bad argument)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    want_json = "--json" in argv
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return fail(exc.prog, exc.message, want_json)
    except SystemExit as exc:  # --help / --version
        return exc.code if isinstance(exc.code, int) else 0
    as_json = bool(args.json)
    try:
        # one line on stderr on failure, so numerical warnings are not printed (the library raises instead)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            out, lines = args.func(args)
        text = json.dumps(plain(out), allow_nan=False) if as_json else "\n".join(lines)
    except (ValueError, ParawristError, np.linalg.LinAlgError) as exc:
        return fail(f"{PROG} {args.command}", str(exc), as_json)
    except OSError as exc:
        return fail(f"{PROG} {args.command}", f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "), as_json)
    print(text)
    return 0
