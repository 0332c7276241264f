"""Catalogue of bad argument values per argument kind, and the rule every call must obey (issue 9).

Used by ``tests/test_bad_inputs.py``.  A *kind* describes what an argument is ("design",
"angles (..., 3)", "scalar > 0", ...); each kind has a list of ``(label, value)`` bad values.
Good values are not here: they depend on the callable (a step that keeps the call fast for
``angle_ranges`` is not the one of ``fk_geometric``), so the registry in the test gives them.

The rule (:func:`judge`), for one call with one bad argument and every other argument good:

* it raises a ``ValueError``/``TypeError`` subclass or a ``parawrist.ParawristError`` subclass
  whose message names the argument (or, for a design, ``design`` or a design field), or
* it returns a result in which every number is finite (arrays, floats, dataclass fields,
  dict values, the text of strings such as MJCF XML),
* within :data:`TIME_LIMIT` seconds.

A value whose label is in :data:`MUST_REFUSE` has no finite answer that is right (an angle float64
cannot hold, a bool read as 1.0, a masked array whose mask would be ignored): the call must raise
(issue 17, "silently wrong").

Generic errors fail whatever their message: ``IndexError``, ``AttributeError``, ``KeyError``,
``OverflowError``, ``ZeroDivisionError``, ``numpy.linalg.LinAlgError`` (a ``ValueError``
subclass, so it is excluded by name), ``RecursionError``, ``MemoryError``, ...
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import re
import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import parawrist as pw

#: Seconds one call may take (the good calls of the registry take well under 0.5 s once compiled).
TIME_LIMIT = 5.0

NAN, INF = math.nan, math.inf


def _vec(x: float) -> list[float]:
    return [x, x, x]


def _one(good: list[float], x: Any) -> list[Any]:
    """``good`` with its first component replaced by ``x`` (the others stay sensible)."""
    return [x, *good[1:]]


#: Labels of bad values that must be refused: a finite result would be silently wrong (issue 17).
MUST_REFUSE = frozenset({
    "bool-array", "bool-list", "bool-in-list", "masked",              # numbers that are not numbers
    "huge-1e15", "huge-1e15-array", "huge-1e15-one", "beyond-1e6",    # angles float64 cannot hold
})


def _masked(good: Any) -> np.ma.MaskedArray:
    """``good`` as a masked array with its first element masked."""
    g = np.asarray(good, dtype=float)
    mask = np.zeros(g.shape, dtype=bool)
    mask.flat[0] = True
    return np.ma.masked_array(g, mask=mask)


#: Bad values of a (..., 3) float argument (angles, rates, forces, legs, points).
def vec3_bad(good: list[float]) -> list[tuple[str, Any]]:
    return [
        ("nan", _one(good, NAN)),
        ("inf", _one(good, INF)),
        ("-inf", _one(good, -INF)),
        ("huge-1e308", _vec(1e308)),
        ("huge-1e160", _vec(1e160)),
        ("huge-1e200", _one(good, 1e200)),
        ("shape-(2,)", good[:2]),
        ("shape-(4,)", [*good, 0.1]),
        ("shape-(3,2)", [good[:2]] * 3),
        ("scalar", 0.1),
        ("ragged", [good, good[:2]]),
        ("complex", _one(good, 0.1 + 1j)),
        ("string", "abc"),
        ("string-list", ["a", "b", "c"]),
        ("None", None),
        ("bool", True),
        ("bool-list", [True, False, True]),
        ("bool-array", np.array([True, False, True])),
        ("bool-in-list", [True, *good[1:]]),
        ("masked", _masked(good)),
        ("object", object()),
        ("dict", {"roll": 0.1}),
    ]


#: Bad values of an orientation (..., 3), rad: those of any (..., 3) array and angles beyond
#: ``tolerances.MAX_POSE_ANGLE`` (1e6 rad), as lists (the checked path) and float64 arrays (the
#: single-state fast paths).
def angles_bad(good: list[float]) -> list[tuple[str, Any]]:
    return [*vec3_bad(good), ("huge-1e15", _vec(1e15)), ("huge-1e15-array", np.array(_vec(-1e15))),
            ("huge-1e15-one", np.array(_one(good, 1e15))), ("beyond-1e6", np.array(_one(good, 2e6)))]


def legs_bad(good: list[float]) -> list[tuple[str, Any]]:
    return [*vec3_bad(good), ("zero", _vec(0.0)), ("negative", [-g for g in good]), ("huge-1e7", _vec(1e7))]


def series_bad(good: np.ndarray) -> list[tuple[str, Any]]:
    """Bad values of an (n, 3) time series (``good`` is the good series)."""
    g = np.asarray(good, dtype=float)
    nan_row, inf_row, huge = g.copy(), g.copy(), g.copy()
    nan_row[len(g) // 2, 1] = NAN
    inf_row[-1, 0] = INF
    huge[len(g) // 2] = 1e308
    rag = [list(r) for r in g[:3]]
    rag[1] = rag[1][:2]
    return [
        ("nan-row", nan_row),
        ("inf-row", inf_row),
        ("huge-row", huge),
        ("all-1e160", np.full_like(g, 1e160)),
        ("shape-(n,2)", g[:, :2]),
        ("shape-(n,4)", np.c_[g, g[:, :1]]),
        ("shape-(3,n)", g.T.copy() if len(g) != 3 else g[:, :2]),
        ("shape-(n,3,1)", g[..., None]),
        ("ragged", rag),
        ("complex", g + 1j),
        ("string", "abc"),
        ("None", None),
        ("bool", True),
        ("bool-array", np.ones(g.shape, dtype=bool)),
        ("masked", _masked(g)),
        ("object", object()),
    ]


_NUM_COMMON: list[tuple[str, Any]] = [
    ("nan", NAN),
    ("inf", INF),
    ("-inf", -INF),
    ("huge-1e308", 1e308),
    ("None", None),
    ("string", "x"),
    ("bool", True),
    ("complex", 1 + 1j),
    ("list", [0.1, 0.2]),
    ("object", object()),
]

#: A size, step, period or tolerance: > 0 (work bounded by it).
POS_BAD: list[tuple[str, Any]] = [
    *_NUM_COMMON,
    ("zero", 0.0),
    ("negative", -1.0),
    ("tiny-1e-308", 1e-308),
    ("tiny-1e-17", 1e-17),
    ("huge-1e160", 1e160),
]

#: A real number without a sign constraint (an angle, a gain offset).
REAL_BAD: list[tuple[str, Any]] = [*_NUM_COMMON, ("huge-1e160", 1e160), ("-huge-1e308", -1e308)]

#: A real angle that becomes part of an orientation (a pitch, a preferred roll, a twist), rad.
ANGLE_REAL_BAD: list[tuple[str, Any]] = [*REAL_BAD, ("huge-1e15", 1e15), ("huge-1e15-array", np.array([1e15])),
                                         ("masked", _masked([0.1, 0.2])), ("bool-array", np.array([True, False]))]

#: An integer count >= 1 (sizes, iterations, chunks, workers).
INT_BAD: list[tuple[str, Any]] = [
    ("zero", 0),
    ("negative", -1),
    ("fraction", 1.5),
    ("nan", NAN),
    ("inf", INF),
    ("huge-1e308", 1e308),
    ("huge-2**62", 2**62),
    ("None", None),
    ("string", "x"),
    ("bool", True),
    ("complex", 1 + 1j),
    ("list", [1, 2]),
]

SEED_BAD: list[tuple[str, Any]] = [
    ("negative", -1),
    ("fraction", 1.5),
    ("nan", NAN),
    ("inf", INF),
    ("string", "abc"),
    ("bool", True),
    ("huge-2**80", 2**80),
    ("list", [1, 2]),
    ("complex", 1 + 1j),
]

BOOL_BAD: list[tuple[str, Any]] = [("string", "yes"), ("int-2", 2), ("None", None), ("nan", NAN), ("list", [True])]

STR_BAD: list[tuple[str, Any]] = [("unknown", "no-such-choice"), ("empty", ""), ("None", None), ("int", 3), ("list", ["a"])]

DESIGN_BAD: list[tuple[str, Any]] = [
    ("None", None),
    ("string", "x"),
    ("float", 3.0),
    ("dict", {"h": 0.25, "rb": 0.11, "rp": 0.135}),
    ("list", [1.0, 2.0]),
    ("object", object()),
]

#: An options/parameters object (NewtonOptions, MassModel, Weights, ...): wrong objects.
OBJECT_BAD: list[tuple[str, Any]] = [
    ("string", "x"),
    ("float", 3.0),
    ("dict", {"tol": 1e-3}),
    ("object", object()),
    ("design", pw.Design.preset("paper-initial")),
]

#: A callable argument (progress callbacks, controllers as functions).
CALLABLE_BAD: list[tuple[str, Any]] = [("string", "x"), ("int", 3), ("list", [1])]

#: A (lo, hi) pair of floats.
RANGE_BAD: list[tuple[str, Any]] = [
    ("nan", (NAN, 0.5)),
    ("inf", (-INF, INF)),
    ("huge", (-1e308, 1e308)),
    ("reversed", (0.5, -0.5)),
    ("length-1", (0.1,)),
    ("length-3", (0.1, 0.2, 0.3)),
    ("string", "x"),
    ("None", None),
    ("complex", (1j, 0.5)),
    ("bool", (True, True)),
    ("scalar", 0.3),
]


def tuple3_bad(good: tuple[float, float, float]) -> list[tuple[str, Any]]:
    """A fixed (3,) tuple field (gains, payload_com, gravity)."""
    g = list(good)
    return [
        ("nan", tuple(_one(g, NAN))),
        ("inf", tuple(_one(g, INF))),
        ("huge-1e200", tuple(_one(g, 1e200))),
        ("huge-1e308", tuple(_vec(1e308))),
        ("length-2", tuple(g[:2])),
        ("string", "x"),
        ("None", None),
        ("complex", tuple(_one(g, 1j))),
        ("bool", (True, True, True)),
        ("scalar", 0.3),
    ]


def matrix_bad(good: np.ndarray) -> list[tuple[str, Any]]:
    """A (..., k, m) array argument (Jacobians, objective tables, design rows)."""
    g = np.asarray(good, dtype=float)
    nan, inf, huge = g.copy(), g.copy(), g.copy()
    nan.flat[0], inf.flat[-1], huge.flat[0] = NAN, INF, 1e308
    return [
        ("nan", nan),
        ("inf", inf),
        ("huge-1e308", huge),
        ("all-1e160", np.full_like(g, 1e160)),
        ("1-D", g.ravel()[:3].copy()),
        ("last-axis-short", g[..., :-1].copy()),
        ("ragged", [list(g.reshape(-1, g.shape[-1])[0]), [0.1]]),
        ("complex", g + 1j),
        ("string", "abc"),
        ("None", None),
        ("bool", True),
        ("empty", np.zeros((0,) + g.shape[1:])),
        ("bool-array", np.ones(g.shape, dtype=bool)),
        ("masked", _masked(g)),
    ]


# --------------------------------------------------------------------------------------------
# The rule


@dataclasses.dataclass
class Verdict:
    ok: bool
    kind: str  # "ok", "generic-error", "unnamed-error", "nonfinite", "timeout"
    detail: str


_GENERIC = (
    IndexError,
    AttributeError,
    KeyError,
    OverflowError,
    ZeroDivisionError,
    np.linalg.LinAlgError,
    RecursionError,
    MemoryError,
    AssertionError,
    NameError,
    UnboundLocalError,
    NotImplementedError,
    StopIteration,
)
_NONFINITE_WORD = re.compile(r"(?i)(?<![\w.])[-+]?(nan|inf|infinity)(?![\w])")


def names_argument(message: str, names: tuple[str, ...]) -> bool:
    """Does ``message`` name one of ``names`` as a word (``q`` does not match inside ``qd``)?"""
    for n in names:
        if re.search(r"(?<![A-Za-z0-9_])" + re.escape(n) + r"(?![A-Za-z0-9_])", message, flags=re.IGNORECASE):
            return True
    return False


def nonfinite_paths(obj: Any, path: str = "result", depth: int = 0, seen: set | None = None) -> list[str]:
    """Where ``obj`` holds a NaN or an infinity (arrays, numbers, containers, dataclasses, text)."""
    seen = set() if seen is None else seen
    if depth > 6 or id(obj) in seen:
        return []
    if isinstance(obj, (bool, np.bool_)) or obj is None:
        return []
    if isinstance(obj, (int, np.integer)):
        return []
    if isinstance(obj, (float, np.floating)):
        return [] if math.isfinite(obj) else [f"{path}={obj}"]
    if isinstance(obj, (complex, np.complexfloating)):
        return [] if (math.isfinite(obj.real) and math.isfinite(obj.imag)) else [f"{path}={obj}"]
    if isinstance(obj, str):
        m = _NONFINITE_WORD.search(obj)
        return [f"{path} text contains {m.group(0)!r} near {obj[max(0, m.start() - 40):m.end() + 20]!r}"] if m else []
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc":
            bad = ~np.isfinite(obj)
            if bad.any():
                return [f"{path}: {int(bad.sum())} of {obj.size} non-finite"]
            return []
        if obj.dtype.kind == "O":
            seen.add(id(obj))
            out: list[str] = []
            for i, v in enumerate(obj.ravel()[:64]):
                out += nonfinite_paths(v, f"{path}[{i}]", depth + 1, seen)
            return out
        return []
    seen.add(id(obj))
    if isinstance(obj, Mapping):
        out = []
        for k, v in list(obj.items())[:200]:
            if isinstance(k, str) and k.startswith("_"):
                continue
            out += nonfinite_paths(v, f"{path}[{k!r}]", depth + 1, seen)
        return out
    if isinstance(obj, (list, tuple)):
        out = []
        for i, v in enumerate(obj[:200]):
            out += nonfinite_paths(v, f"{path}[{i}]", depth + 1, seen)
        return out
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = []
        for f in dataclasses.fields(obj):
            if f.name.startswith("_"):
                continue
            out += nonfinite_paths(getattr(obj, f.name), f"{path}.{f.name}", depth + 1, seen)
        return out
    if hasattr(obj, "_fields") and isinstance(obj, tuple):  # namedtuple (covered above) - defensive
        return []
    mod = type(obj).__module__ or ""
    if mod.startswith("parawrist") and hasattr(obj, "__dict__"):
        out = []
        for k, v in vars(obj).items():
            if not k.startswith("_"):
                out += nonfinite_paths(v, f"{path}.{k}", depth + 1, seen)
        return out
    return []


class CallTimeout(BaseException):
    """Raised inside a call's thread once it is over its time limit."""


def _in_compiler(th: threading.Thread) -> bool:
    """Is ``th`` inside Numba (compiling)?  An asynchronous exception there can corrupt its state."""
    frame = sys._current_frames().get(th.ident)
    while frame is not None:
        f = frame.f_code.co_filename
        if "/numba/" in f or "/llvmlite/" in f:
            return True
        frame = frame.f_back
    return False


def call_with_limit(fn: Callable[[], Any], limit: float = TIME_LIMIT) -> tuple[str, Any, float]:
    """Run ``fn()`` in a daemon thread; ``("return", value)``, ``("raise", exc)`` or ``("timeout", None)``.

    A thread rather than ``signal.alarm``: the compiled kernels run with ``nogil=True`` and do not
    return to the interpreter, so an alarm's Python handler would only run once the kernel ends
    (minutes later); the main thread, waiting on the GIL-free kernel, times out on time.  A call
    that times out in Python code is stopped by an asynchronous :class:`CallTimeout` raised in its
    thread; one inside a compiled kernel keeps its (GIL-free) thread until the kernel returns.
    """
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
            box["how"] = "return"
        except BaseException as exc:  # noqa: BLE001 - the verdict classifies it
            box["value"] = exc
            box["how"] = "raise"

    t0 = time.perf_counter()
    th = threading.Thread(target=run, daemon=True, name="bad-input-call")
    th.start()
    th.join(limit)
    elapsed = time.perf_counter() - t0
    if th.is_alive():
        if not _in_compiler(th):
            ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(th.ident), ctypes.py_object(CallTimeout))
            th.join(0.2)
        return "timeout", None, elapsed
    return box["how"], box["value"], elapsed


def judge(
    fn: Callable[[], Any],
    names: tuple[str, ...],
    *,
    limit: float = TIME_LIMIT,
    allow_nonfinite: Callable[[Any], Any] | None = None,
) -> Verdict:
    """Apply the rule of the module docstring to the call ``fn()``; ``names`` name the bad argument."""
    how, value, elapsed = call_with_limit(fn, limit)
    if how == "timeout":
        return Verdict(False, "timeout", f"still running after {elapsed:.1f} s")
    if how == "raise":
        exc = value
        msg = f"{type(exc).__module__}.{type(exc).__name__}: {str(exc)[:300]}"
        if isinstance(exc, _GENERIC) or not isinstance(exc, (ValueError, TypeError, pw.ParawristError)):
            return Verdict(False, "generic-error", msg)
        if not names_argument(str(exc), names):
            return Verdict(False, "unnamed-error", f"{msg}  (does not name {' / '.join(names[:4])})")
        return Verdict(True, "ok", msg)
    result = value if allow_nonfinite is None else allow_nonfinite(value)
    bad = nonfinite_paths(result)
    if bad:
        return Verdict(False, "nonfinite", "; ".join(bad[:4]))
    if elapsed > limit:
        return Verdict(False, "timeout", f"returned after {elapsed:.1f} s")
    return Verdict(True, "ok", "finite result")
