"""The fitness of the paper's workspace optimisation (§5.1, Eq. 3).

A design is scored by the D ranges of its workspace (each angle moved from
home with the other two held at zero, ``CONVENTIONS.md``) against how far its
size is from a desired size.  D ranges are in **degrees** and lengths in
**centimetres** inside the formula (the paper's units, so its weights apply
unchanged); everything going in and out of this module is SI / radians.

Two entry points:

* :func:`fitness` scores :class:`~parawrist.Design` objects (one or many).
* :func:`fitness_array` scores rows ``(h, rb, rp[, delta])`` of a float array; it
  is the GA's inner loop and the unit of work sent to Dask workers
  (:mod:`parawrist.optimize.distributed`).  A row whose design fails validation
  (``Design`` raises ``ValueError``, e.g. the home pose needs legs outside the
  stroke) gets the penalised fitness :data:`INVALID_FITNESS`, never NaN.
"""

from __future__ import annotations

import math
from dataclasses import Field, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from .._validate import as_vectors, real_array
from ..design import Design, as_design
from ..tolerances import DESIGN_LENGTH
from ..workspace.maps import check_walks, ranges_many, walk_options

__all__ = [
    "Weights", "Desired", "PAPER_WEIGHTS", "PAPER_DESIRED", "INVALID_FITNESS", "DEFAULT_STEP",
    "DEFAULT_REFINE_TOL", "fitness", "fitness_array", "fitness_from_ranges", "size_deviation",
    "designs_from_array", "ranges_array", "default_base",
]

#: Walking step of the D ranges, rad (1 deg: the default of :func:`parawrist.angle_ranges`).
DEFAULT_STEP = math.radians(1.0)
#: Bisection tolerance of each D-range limit, rad (the default of :func:`parawrist.angle_ranges`).
DEFAULT_REFINE_TOL = 1e-6
#: Fitness of a design that fails validation.  A valid design scores at least
#: ``-(d |h-h_d| + e |r_b-r_bd| + f |r_p-r_pd|)`` (D ranges are >= 0), i.e. above -1e4 with the paper's weights for
#: any design whose sizes are each within 4 m of the desired ones: the penalty
#: ranks every invalid design below every valid one that a GA box can hold.
INVALID_FITNESS = -1.0e4


class _NumberFields:
    """Frozen dataclasses of plain numbers: validated on construction, built from a mapping or a sequence."""

    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]  # set by @dataclass on each subclass
    _label = ""
    _positive = False
    _unit = ""

    def __post_init__(self) -> None:
        for fl in fields(self):
            v = getattr(self, fl.name)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{self._label}.{fl.name}: expected a number, got {v!r}") from None
            if not math.isfinite(v) or (self._positive and v <= 0):
                want = f"a positive {self._unit}" if self._positive else "finite"
                raise ValueError(f"{self._label}.{fl.name}: must be {want}, got {v}")
            object.__setattr__(self, fl.name, v)

    @classmethod
    def coerce(cls, x):
        """An instance from itself, a mapping of its fields or a sequence of its values in order."""
        if isinstance(x, cls):
            return x
        names = [fl.name for fl in fields(cls)]
        if isinstance(x, dict):
            unknown = sorted(set(x) - set(names))
            if unknown:
                raise ValueError(f"{cls._label}: unknown field(s) {unknown}; expected {', '.join(names)}")
            return cls(**x)
        if isinstance(x, (str, bytes)) or not isinstance(x, (tuple, list, np.ndarray)):
            raise TypeError(f"{cls._label}: expected a {cls.__name__}, a mapping of its fields or a sequence of "
                            f"{len(names)} numbers, got {type(x).__name__}")
        vals = tuple(x)
        if len(vals) != len(names):
            count = {3: "three", 6: "six"}.get(len(names), str(len(names)))
            raise ValueError(f"{cls._label}: expected {count} numbers ({', '.join(names)}), got {len(vals)}")
        return cls(*vals)


@dataclass(frozen=True)
class Weights(_NumberFields):
    """Weights of Eq. 3: per degree of D range (a, b, c) and per centimetre of size error (d, e, f).

    Defaults are the paper's (§5.1): a = 2 (pitch), b = 2 (yaw), c = 0.05 (roll),
    d = 10 (h), e = 5 (r_b), f = 5 (r_p).
    """

    a: float = 2.0
    b: float = 2.0
    c: float = 0.05
    d: float = 10.0
    e: float = 5.0
    f: float = 5.0

    _label = "weights"


@dataclass(frozen=True)
class Desired(_NumberFields):
    """Desired sizes of Eq. 3, m.  Defaults: the paper's h_d = 20 cm, r_bd = r_pd = 15 cm (§5.1)."""

    h: float = 0.20
    rb: float = 0.15
    rp: float = 0.15

    _label, _positive, _unit = "desired", True, "length in m"


PAPER_WEIGHTS = Weights()
PAPER_DESIRED = Desired()


def default_base() -> Design:
    """The design whose non-geometric fields (stroke, bodies, limits) the optimisers keep: the defaults."""
    return Design.preset("paper-initial")


def fitness_from_ranges(D, geom, *, weights=PAPER_WEIGHTS, desired=PAPER_DESIRED) -> np.ndarray:
    """Eq. 3 from D ranges and sizes.

    ``fitness = a D_pitch + b D_yaw + c D_roll - d |h - h_d| - e |r_b - r_bd| - f |r_p - r_pd|``
    with D in degrees and lengths in centimetres (paper §5.1, Eq. 3; the
    assignment of a, b, c to pitch, yaw, roll is that of ``CONVENTIONS.md``).

    Parameters
    ----------
    D : array_like, shape (..., 3), rad
        ``D_roll, D_pitch, D_yaw``.
    geom : array_like, shape (..., 3), m
        ``h, rb, rp``.

    Returns
    -------
    ndarray, shape (...)
    """
    w = Weights.coerce(weights)
    des = Desired.coerce(desired)
    D = as_vectors(D, "D")
    geom = as_vectors(geom, "geom")
    if np.any(np.abs(D) > 2.0 * math.pi + 1e-9):
        raise ValueError("D: a range of an angle lies in [0, 2 pi] rad")
    if np.any(np.abs(geom) > DESIGN_LENGTH[1]):
        raise ValueError(f"geom: h, rb, rp must lie in [-{DESIGN_LENGTH[1]:g}, {DESIGN_LENGTH[1]:g}] m")
    try:
        np.broadcast_shapes(D.shape, geom.shape)
    except ValueError:
        raise ValueError(f"D, geom: shapes {D.shape} and {geom.shape} do not broadcast") from None
    return _eq3(D, geom, w, des)


def _eq3(D: np.ndarray, geom: np.ndarray, w: Weights, des: Desired) -> np.ndarray:
    """Eq. 3 of validated D ranges (rad) and sizes (m)."""
    Dd = np.degrees(D)
    g = geom * 100.0  # m -> cm
    return (w.a * Dd[..., 1] + w.b * Dd[..., 2] + w.c * Dd[..., 0]
            - w.d * np.abs(g[..., 0] - 100.0 * des.h)
            - w.e * np.abs(g[..., 1] - 100.0 * des.rb)
            - w.f * np.abs(g[..., 2] - 100.0 * des.rp))


def size_deviation(geom, desired=PAPER_DESIRED) -> np.ndarray:
    """``|h - h_d| + |r_b - r_bd| + |r_p - r_pd|``, m, of rows ``(h, rb, rp, ...)``, shape (..., >=3) -> (...)."""
    des = Desired.coerce(desired)
    g = real_array("geom", geom)
    if g.ndim == 0 or g.shape[-1] < 3:
        raise ValueError(f"geom: expected rows (h, rb, rp, ...) of shape (..., >=3), got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError("geom: contains a non-finite value")
    return np.abs(g[..., 0] - des.h) + np.abs(g[..., 1] - des.rb) + np.abs(g[..., 2] - des.rp)


def _as_rows(X) -> np.ndarray:
    X = real_array("X", X)
    if X.ndim == 1:
        X = X[None]
    if X.ndim != 2 or X.shape[1] not in (3, 4):
        raise ValueError(f"X: expected rows (h, rb, rp) or (h, rb, rp, delta), got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("X: contains a non-finite value")
    if X.shape[1] == 3:
        X = np.column_stack([X, np.zeros(len(X))])
    return X


def designs_from_array(X, base: Design | None = None) -> list[Design | None]:
    """One validated design per row ``(h, rb, rp[, delta])`` (m, m, m, rad); ``None`` where invalid.

    The other fields (stroke, bodies, limits) are those of ``base`` (default :func:`default_base`).
    """
    base = default_base() if base is None else as_design(base, "base")
    out: list[Design | None] = []
    for h, rb, rp, delta in _as_rows(X):
        try:
            out.append(base.replace(h=float(h), rb=float(rb), rp=float(rp), delta=float(delta), name="candidate"))
        except ValueError:
            out.append(None)
    return out


def ranges_array(X, *, base: Design | None = None, step: float = DEFAULT_STEP,
                 refine_tol: float = DEFAULT_REFINE_TOL) -> tuple[np.ndarray, np.ndarray]:
    """D-range limits of rows ``(h, rb, rp[, delta])``.

    Returns
    -------
    lim : ndarray, shape (n, 3, 2), rad
        Lower / upper limits of roll, pitch, yaw (zeros for invalid rows).
    valid : ndarray bool, shape (n,)
        Whether the row's design passed validation.
    """
    step, refine_tol = walk_options(step, refine_tol)
    X = _as_rows(X)
    check_walks(len(X), step, refine_tol, name="X, step")  # before building a design per row
    designs = designs_from_array(X, base)
    valid = np.array([d is not None for d in designs], dtype=bool)
    lim = np.zeros((len(designs), 3, 2))
    if valid.any():
        lim[valid] = ranges_many([d for d in designs if d is not None], step=step, refine_tol=refine_tol)
    return lim, valid


def fitness_array(X, *, base: Design | None = None, weights=PAPER_WEIGHTS, desired=PAPER_DESIRED,
                  step: float = DEFAULT_STEP, refine_tol: float = DEFAULT_REFINE_TOL) -> np.ndarray:
    """Eq. 3 (:func:`fitness_from_ranges`) of rows ``(h, rb, rp[, delta])``, m / rad.

    A row whose design fails validation scores :data:`INVALID_FITNESS` (never NaN).
    Each row is evaluated on its own, so the result does not depend on how the
    rows are split into chunks.

    Returns
    -------
    ndarray, shape (n,)
    """
    X = _as_rows(X)
    w, des = Weights.coerce(weights), Desired.coerce(desired)
    lim, valid = ranges_array(X, base=base, step=step, refine_tol=refine_tol)
    f = np.full(len(X), INVALID_FITNESS)
    # only valid rows are scored: an invalid row's sizes may be absurd (1e308 m)
    f[valid] = _eq3(lim[valid, :, 1] - lim[valid, :, 0], X[valid, :3], w, des)
    return f


def fitness(design_or_list, *, weights=PAPER_WEIGHTS, desired=PAPER_DESIRED, step: float = DEFAULT_STEP,
            refine_tol: float = DEFAULT_REFINE_TOL):
    """Eq. 3 of one design (-> float) or a sequence of designs (-> ndarray (n,)).

    Parameters
    ----------
    design_or_list : Design or sequence of Design
    weights : Weights, mapping or 6 numbers
        Per degree (a, b, c) and per centimetre (d, e, f); default the paper's.
    desired : Desired, mapping or (h, rb, rp) m
        Default the paper's (0.20, 0.15, 0.15) m.
    step, refine_tol : float, rad
        Of the D ranges (:func:`parawrist.workspace.ranges_many`).
    """
    single = isinstance(design_or_list, Design)
    if not single and not isinstance(design_or_list, (list, tuple)):
        as_design(design_or_list, "design_or_list")
    designs = [design_or_list] if single else list(design_or_list)
    for d in designs:
        as_design(d, "design_or_list")
    w, des = Weights.coerce(weights), Desired.coerce(desired)
    step, refine_tol = walk_options(step, refine_tol)
    lim = ranges_many(designs, step=step, refine_tol=refine_tol)
    geom = np.array([[d.h, d.rb, d.rp] for d in designs]).reshape(-1, 3)
    f = _eq3(lim[..., 1] - lim[..., 0], geom, w, des)
    return float(f[0]) if single else f
