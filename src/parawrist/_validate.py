"""Small helpers shared by the public functions and result records (internal).

Input checks that name the offending argument, read-only arrays for frozen results, and the
base of the metrics records.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from .tolerances import MAX_LEG, MAX_POSE_ANGLE, POSE_SECONDS, RESCALE_MAGNITUDE

_F64 = np.dtype(np.float64)
_SHAPE3 = (3,)


def as_vectors(x: ArrayLike, name: str, last: int = 3) -> NDArray[np.float64]:
    """Return ``x`` as a float64 array of shape ``(..., last)``; raise ``ValueError`` otherwise.

    Rejects non-numeric input (booleans and masked arrays included, :func:`real_array`), a wrong
    trailing dimension and non-finite values, naming ``name`` in the message.
    """
    arr = real_array(name, x)
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ValueError(f"{name}: expected an array of shape (..., {last}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains a non-finite value at index {tuple(int(i) for i in bad)}")
    return arr


def as_angles(x: ArrayLike, name: str, last: int | None = 3) -> NDArray[np.float64]:
    """Orientations (or other angles) ``x`` as a finite float64 ``(..., last)`` array, rad, with
    ``|angle| <= MAX_POSE_ANGLE``; else ``ValueError`` naming ``name``.  ``last=None``: any shape
    (a pitch, a roll per target).

    The one check of every angle argument (``q``, guesses, track starts, unwrapping targets):
    beyond :data:`~parawrist.tolerances.MAX_POSE_ANGLE` float64 no longer holds the angle meant
    (at 1e15 rad neighbouring floats are 0.125 rad apart).  One reduction ``max |x|`` checks
    finiteness and the bound at once (NaN fails the comparison), as cheap as the finiteness test
    of :func:`as_vectors` it replaces.
    """
    arr = real_array(name, x)
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise ValueError(f"{name}: expected an array of shape (..., {last}), got shape {arr.shape}")
    if arr.size:
        if arr.size <= 8:  # one pose or two: plain floats are ~5x cheaper than a NumPy reduction
            ok = all(-MAX_POSE_ANGLE <= v <= MAX_POSE_ANGLE for v in arr.ravel().tolist())
        else:
            ok = bool(np.abs(arr).max() <= MAX_POSE_ANGLE)
        if not ok:
            _angle_error(arr, name)
    return arr


def _angle_error(arr: NDArray[np.float64], name: str) -> None:
    """Raise the ``ValueError`` of an angle array that failed :func:`as_angles`'s test."""
    def at(idx: Any) -> str:
        return f" at index {tuple(int(i) for i in idx)}" if arr.ndim else ""

    finite = np.isfinite(arr)
    if not finite.all():
        raise ValueError(f"{name}: contains a non-finite value{at(np.argwhere(~finite)[0] if arr.ndim else ())}")
    bad = np.argwhere(np.abs(arr) > MAX_POSE_ANGLE)[0] if arr.ndim else ()
    v = float(arr[tuple(bad)])
    raise ValueError(
        f"{name}: angle {v:g} rad{at(bad)} is beyond the +-{MAX_POSE_ANGLE:g} rad accepted (float64 angles there "
        f"are {float(np.spacing(abs(v))):.3g} rad apart; the bound keeps that below "
        f"{float(np.spacing(MAX_POSE_ANGLE)):.2g} rad); reduce the angles modulo 2 pi")


def _has_bool(seq: Any) -> bool:
    """Does a (nested) list or tuple hold a bool?  (NumPy reads ``[True, 0.5]`` as ``[1.0, 0.5]``.)"""
    for v in seq:
        tv = type(v)
        if tv is float or tv is int:
            continue
        if tv is bool or tv is np.bool_:
            return True
        if (tv is list or tv is tuple) and _has_bool(v):
            return True
        if tv is np.ndarray and v.dtype.kind == "b":
            return True
    return False


def real_array(name: str, x: Any) -> NDArray[np.float64]:
    """``x`` as a float64 array of any shape (not checked for finiteness); else ``ValueError`` naming ``name``.

    Refuses complex values, strings, booleans (a bool array or a list holding ``True``: NumPy would
    read them as 1.0 and 0.0), ragged nested lists and objects NumPy cannot read as numbers, and,
    with ``TypeError``, masked arrays with a masked element (the mask would be ignored; one with
    nothing masked is read as its data).  Other ndarray subclasses (``np.matrix``, memory maps) are
    read as the plain ndarray of their numbers.
    """
    if type(x) is np.ndarray and x.dtype is _F64:  # the exact-type test first: the common case pays ~40 ns
        return x
    if isinstance(x, (str, bytes)):
        raise ValueError(f"{name}: expected numbers, got the string {x!r}")
    if x is None:
        raise ValueError(f"{name}: expected numbers, got None")
    if isinstance(x, np.ma.MaskedArray):
        if np.ma.getmaskarray(x).any():
            raise TypeError(f"{name}: masked arrays are not supported (the mask would be ignored): "
                            "fill or drop the masked values first")
        x = np.ma.getdata(x)  # nothing masked: its numbers
    try:
        raw = np.asarray(x)  # ndarray subclasses (np.matrix) become plain ndarrays
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise ValueError(f"{name}: expected a regular array of numbers (not a ragged list), got {type(x).__name__}") from exc
    kind = raw.dtype.kind
    if kind == "b" or (kind in "iuf" and isinstance(x, (list, tuple)) and _has_bool(x)):
        raise ValueError(f"{name}: expected numbers, got booleans (True/False would be read as 1.0/0.0); "
                         "pass floats")
    if kind == "c":
        raise ValueError(f"{name}: expected real numbers, got complex values")
    if kind not in "iufO":
        raise ValueError(f"{name}: expected numbers, got {type(x).__name__} of dtype {raw.dtype}")
    if kind == "O" and any(isinstance(v, (bool, np.bool_, np.ma.MaskedArray)) for v in raw.ravel().tolist()):
        raise ValueError(f"{name}: expected numbers, got booleans or masked values among them")
    try:
        return np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {type(x).__name__}") from exc


def as_matrices(x: ArrayLike, name: str, rows: int | None, cols: int) -> NDArray[np.float64]:
    """``x`` as a finite float64 array of shape ``(..., rows, cols)`` (``rows=None``: ``(n, cols)``, 2-D).

    Refuses complex values, strings, ragged lists, a wrong shape and non-finite values, naming ``name``.
    """
    arr = real_array(name, x)
    if rows is None:
        if arr.ndim != 2 or arr.shape[1] != cols:
            raise ValueError(f"{name}: expected an array of shape (n, {cols}), got shape {arr.shape}")
    elif arr.ndim < 2 or arr.shape[-2:] != (rows, cols):
        raise ValueError(f"{name}: expected an array of shape (..., {rows}, {cols}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains a non-finite value at index {tuple(int(i) for i in bad)}")
    return arr


def as_legs(legs: ArrayLike) -> NDArray[np.float64]:
    """Leg lengths as float64 ``(..., 3)``, m: finite and positive, else ``ValueError``."""
    legs = as_vectors(legs, "legs")
    if np.any(legs <= 0.0):
        raise ValueError(f"legs: leg lengths must be positive, got min {legs.min():g} m")
    if np.any(legs > MAX_LEG):
        raise ValueError(f"legs: leg lengths must be <= {MAX_LEG:g} m, got max {legs.max():g} m")
    return legs


def real_number(name: str, v: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``v`` as a finite float (not a bool or a string), optionally > 0 or >= 0; else ``ValueError``."""
    if isinstance(v, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name}: expected a number, got {v!r}")
    try:
        x = float(v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number, got {v!r}") from exc
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {x}")
    if positive and x <= 0.0:
        raise ValueError(f"{name}: must be positive, got {x}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{name}: must be non-negative, got {x}")
    return x


def bounded(name: str, v: Any, lo: float, hi: float, *, unit: str = "", open_lo: bool = False) -> float:
    """``v`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` if ``open_lo``); else ``ValueError`` naming ``name``.

    The check of a size, step or tolerance whose range bounds the work (a step too small for
    the work to end) or keeps the downstream arithmetic finite (a length too large to square).
    """
    x = real_number(name, v)
    if x < lo or x > hi or (open_lo and x == lo):
        left = "(" if open_lo else "["
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name}: must lie in {left}{lo:g}, {hi:g}]{u}, got {x:g}")
    return x


def integer(name: str, v: Any, lo: int, hi: int | None = None) -> int:
    """``v`` as an int in ``[lo, hi]`` (Python or NumPy integer; not a bool, a float such as 1.5 or
    inf, or None); else ``ValueError``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name}: must be an integer {rng}, got {v!r}")
    return int(v)


def instance_of(name: str, v: Any, cls: type | tuple[type, ...]) -> Any:
    """``v`` itself if it is an instance of ``cls``; else ``TypeError`` naming ``name``."""
    if not isinstance(v, cls):
        want = cls.__name__ if isinstance(cls, type) else " or ".join(c.__name__ for c in cls)
        raise TypeError(f"{name}: expected a {want}, got {type(v).__name__}")
    return v


def callable_or_none(name: str, v: Any) -> Any:
    """``v`` if it is ``None`` or callable; else ``TypeError`` naming ``name``."""
    if v is not None and not callable(v):
        raise TypeError(f"{name}: expected a callable or None, got {type(v).__name__}")
    return v


def flag(name: str, v: Any) -> bool:
    """``v`` as a bool (a Python or NumPy bool only); else ``ValueError`` naming ``name``."""
    if not isinstance(v, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {v!r}")
    return bool(v)


def seed_value(seed: Any) -> int:
    """A random seed as an int in ``[0, 2^32)`` (not a bool); else ``ValueError``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**32:
        raise ValueError(f"seed: must be an integer in [0, 2^32), got {seed!r}")
    return int(seed)


def readonly(a: ArrayLike, dtype: DTypeLike = np.float64) -> NDArray[Any]:
    """A read-only C-contiguous copy of ``a`` as ``dtype`` (float64 unless told)."""
    out = np.array(a, dtype=dtype, order="C")
    out.setflags(write=False)
    return out


def freeze(*arrays: NDArray[Any]) -> None:
    """Make the given arrays read-only in place (the fields of a frozen result)."""
    for a in arrays:
        a.setflags(write=False)


class MetricsRecord(dict[str, Any]):
    """Base of the frozen metrics dataclasses: fields as attributes and a read-only dict view.

    A subclass is a ``@dataclass(frozen=True, eq=False)``; its instance is also a read-only
    ``dict`` of its fields (``m["key"]``, ``keys()``, ``items()``, ``in``, iteration, ``==``
    against a plain dict, JSON encoding), so callers written for the dicts these records replace
    keep working.  :meth:`to_dict` is the JSON form: exactly the fields, in order.
    """

    __slots__ = ()

    def __post_init__(self) -> None:
        dict.update(self, ((f.name, getattr(self, f.name)) for f in fields(self)))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """A plain, mutable dict of the fields (the JSON keys)."""
        return dict(self)

    def _read_only(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError(f"{type(self).__name__} is read-only")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = __ior__ = _read_only  # type: ignore[assignment]

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), tuple(getattr(self, f.name) for f in fields(self)))  # type: ignore[arg-type]


def pow2_scale(big: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Exact power-of-two scales that bring magnitudes ``big`` (n,) near 1, or None when none is needed.

    Closed forms that square coordinates over- or underflow beyond ``RESCALE_MAGNITUDE`` (or below
    its inverse): divide those rows by the returned scale (1 for the usual magnitudes, which are
    left bit-identical) and multiply the length-like result back.
    """
    extreme = (big > RESCALE_MAGNITUDE) | ((big < 1.0 / RESCALE_MAGNITUDE) & (big > 0.0))
    if not extreme.any():
        return None
    return np.where(extreme, np.exp2(np.floor(np.log2(np.where(extreme, big, 1.0)))), 1.0)


# --- single-state fast paths (issue 12) --------------------------------------------------------
def vec3_or_none(x: Any) -> NDArray[np.float64] | None:
    """``x`` as a float64 ``(3,)`` array, cheaply, or None: the gate of the single-state fast paths.

    A float64 ndarray of shape (3,) is returned as it is; a list or tuple of exactly three Python
    floats becomes a new array.  Anything else (other dtypes, shapes or containers, ints, bools,
    NumPy scalars, subclasses such as masked arrays) gives None, and the caller takes its checked
    path (:func:`as_vectors`), which converts or refuses it.  The values are not checked here: the
    compiled kernel that receives the array checks them and sends anything the checked path must
    judge back to it.
    """
    t = type(x)
    if t is np.ndarray:
        return x if x.dtype is _F64 and x.shape == _SHAPE3 else None
    if (t is tuple or t is list) and len(x) == 3:
        a, b, c = x
        if type(a) is float and type(b) is float and type(c) is float:
            return np.array(x)
    return None


#: One orientation for the single-state kernels: they check finiteness and the angle bound
#: (``MAX_POSE_ANGLE``) themselves (``_core.single._angles3``), so this is :func:`vec3_or_none`.
angles3_or_none = vec3_or_none


# --- work estimates (issue 17) -------------------------------------------------------------------
def duration_text(seconds: float) -> str:
    """``seconds`` in the largest unit that gives a number >= 1 (days and years from 2 on)."""
    for unit, size, least in (("years", 3.15e7, 2.0), ("days", 86400.0, 2.0), ("h", 3600.0, 1.0), ("min", 60.0, 1.0)):
        if seconds >= least * size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.2g} s"


def size_text(nbytes: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if nbytes >= size:
            return f"{nbytes / size:.3g} {unit}"
    return f"{nbytes:.3g} bytes"


def work_limit(name: str, what: str, amount: float, cap: float, *, unit: str = "poses",
               seconds: float | None = None, nbytes: float | None = None, hint: str = "") -> None:
    """Refuse a call whose estimated work is beyond what it can finish: ``ValueError`` naming ``name``.

    ``amount`` is the estimate (``unit``s, e.g. poses or nodes) of the work ``what`` describes and
    ``cap`` the most a call may take (a bound of :mod:`parawrist.tolerances`); ``seconds`` (default
    ``amount * POSE_SECONDS`` for poses and nodes) and ``nbytes`` say what it would have cost, ``hint``
    what the caller can change.  The message: "step: a 0.286 deg grid of the whole box is 9.95e+08
    nodes (about 14 GB, ~17 min on one core); at most 1e+08 nodes a call, i.e. step >= 0.0107 rad".
    """
    if amount <= cap:
        return
    if seconds is None and unit in ("poses", "nodes"):
        seconds = amount * POSE_SECONDS
    cost = ([f"about {size_text(nbytes)}"] if nbytes else []) + ([f"~{duration_text(seconds)} on one core"] if seconds else [])
    raise ValueError(f"{name}: {what} is {amount:.3g} {unit}" + (f" ({', '.join(cost)})" if cost else "")
                     + f"; at most {cap:.3g} {unit} a call" + (f", i.e. {hint}" if hint else ""))
