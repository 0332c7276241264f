"""Mamdani fuzzy inference, vectorised and compiled (the engine behind §9.2 and §9.3).

One or two crisp inputs, triangular sets, min implication (clip), max
aggregation, centroid defuzzification, computed the way scikit-fuzzy computes
it:

1. scaling and clipping   ``x_n = clip(x / in_scale, lo, hi)`` per input;
2. fuzzification          ``mu_i(x_n)``, the exact triangle value;
3. firing strengths       ``w_ij = min(mu1_i, mu2_j)`` (one input: ``w_i = mu1_i``);
4. cut of output set k    ``c_k = max(w over the rules whose consequent is k)``;
5. aggregation            ``A(y_m) = max_k min(c_k, O_k(y_m))`` on the output grid
   ``y = linspace(lo_out, hi_out, n_out)``, ``O_k`` the output triangles sampled
   there (``skfuzzy.trimf``);
6. centroid               of the piecewise-linear curve through the samples:
   ``skfuzzy.defuzz(y, A, 'centroid')``, its rectangle and triangle special cases
   included (``centroid="sampled"``, the default).  ``centroid="upsampled"``
   instead reproduces ``skfuzzy.control.ControlSystemSimulation``, which first
   inserts into the grid the points where each sampled output set crosses its
   cut level;
7. output                 ``u = out_gain * centroid``.

The two paper controllers are :func:`fuzzy_pd_system` (Tab. 1, inputs e and de)
and :func:`fuzzy_smc_system` (Tab. 3, input v = de + lambda e).  Their tables are
antisymmetric on symmetric partitions, so the output is odd,
``FIS(-x) = -FIS(x)`` and ``FIS(0) = 0`` (to rounding of the output grid,
~1e-16), and it lies within the centroids of the two extreme output sets fired
alone (:attr:`FuzzySystem.output_bounds`).  The Tab. 3 system is non-decreasing
in v.  The Tab. 1 system is non-decreasing in e and in de on the central square
``|e|, |de| <= 0.5`` (normalised) but not everywhere, although the table is
monotone: in the six cells where three or four of the cell's rules share the
consequent PB (or NB), e.g. ``0 < e < 0.5, de > 0.5``, that set's cut is a max
of mins that dips between the rule peaks, and a lower cut of the edge triangle
moves its centroid inwards.  Along e or de the output there falls by up to 0.045
(normalised, n_out = 201; 2.7 % of the output range), e.g. from 0.709 at
``(e, de) = (0, 0.93)`` to 0.664 at ``(0.25, 0.93)``; skfuzzy gives the same
values.  All of this is checked numerically for these two tables, not claimed
for every rule base.

For a control loop in numba code use the compiled scalar kernels
:func:`fis_eval1` / :func:`fis_eval2` (:mod:`parawrist._core.fuzzy`) on :meth:`FuzzySystem.packed` with a scratch
array from :meth:`FuzzySystem.new_work`: one evaluation then costs
``O(n_active_sets * n_out)`` and allocates nothing.  Called from Python they check their
arguments first (a ``ValueError`` naming ``p``, ``x``, ``x1``, ``x2`` or ``work``); inside numba
code they are the unchecked kernels.

The packed layout (float64, 1-D) and the scratch are documented, with named header offsets,
in :mod:`parawrist._core.fuzzy`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from .._core import fuzzy as _fk
from .._core.fuzzy import eval_batch, fis_eval1, fis_eval2
from ..dynamics._checks import number
from ..tolerances import FUZZY_MAX_GRID, MAX_GAIN, MIN_FUZZY_SCALE

__all__ = ["PD_LABELS", "SMC_LABELS", "TAB1", "TAB3", "FuzzySystem", "FuzzyVariable", "fis_eval1", "fis_eval2",
           "fuzzy_pd_system", "fuzzy_smc_system", "rule_table", "uniform_sets"]

# ---------------------------------------------------------------------------- rule bases

#: Labels of the fuzzy PD's inputs (e, de) and output: Negative Big, Negative, Zero, ...
PD_LABELS = ("NB", "N", "Z", "P", "PB")

#: Rules of the fuzzy PD, paper Tab. 1 (rows = error e, columns = its derivative de),
#: as fixed by docs/conventions.md: the misprinted second row label "NB" is read as "N".
TAB1 = (
    ("NB", "NB", "NB", "N", "Z"),
    ("NB", "NB", "N", "Z", "P"),
    ("NB", "N", "Z", "P", "PB"),
    ("N", "Z", "P", "PB", "PB"),
    ("Z", "P", "PB", "PB", "PB"),
)

#: Labels of the fuzzy sliding-mode controller's input v and output w.
SMC_LABELS = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

#: Rules of the P-fuzzy sliding-mode controller per limb, paper Tab. 3, as (v, w) pairs.
#: The paper prints PS -> PB; docs/conventions.md takes it as a misprint for PS -> PS.
TAB3 = (
    ("NB", "NB"), ("NM", "NM"), ("NS", "NS"), ("ZE", "ZE"),
    ("PS", "PS"), ("PM", "PM"), ("PB", "PB"),
)

_MODES = {"sampled": 0, "upsampled": 1}


# ---------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class FuzzyVariable:
    """A universe ``[lo, hi]`` and its triangular fuzzy sets.

    lo, hi : float
        Universe bounds, ``lo < hi``.  Inputs are clipped to them; for the
        output they are the ends of the sampled grid.
    sets : sequence of (left, peak, right)
        Triangles with ``left <= peak <= right`` and ``left < right``;
        ``left == peak`` (or ``peak == right``) is an edge triangle, like
        ``skfuzzy.trimf(x, [-1, -1, -0.5])``.  Stored as a tuple of float triples.
    labels : sequence of str, optional
        One distinct name per set (default ``"0", "1", ...``).
    """

    lo: float
    hi: float
    sets: Sequence[Sequence[float]]
    labels: Sequence[str] = ()

    def __post_init__(self) -> None:
        try:
            lo, hi = float(self.lo), float(self.hi)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"lo, hi: expected numbers, got {self.lo!r}, {self.hi!r}") from exc
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"lo, hi: must be finite, got {lo}, {hi}")
        if not lo < hi:
            raise ValueError(f"lo, hi: the universe needs lo < hi, got lo={lo}, hi={hi}")
        try:
            arr = np.asarray(self.sets, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"sets: expected (left, peak, right) triples, got {self.sets!r}") from exc
        if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
            raise ValueError(f"sets: expected an array of shape (n, 3) with n >= 1, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("sets: values must be finite")
        for k, (a, b, c) in enumerate(arr):
            if not (a <= b <= c and a < c):
                raise ValueError(f"sets: set {k} = ({a}, {b}, {c}) needs left <= peak <= right and left < right")
        if isinstance(self.labels, (str, bytes)) or not isinstance(self.labels, Sequence):
            raise ValueError(f"labels: expected a sequence of names, got {self.labels!r}")
        labels = tuple(str(s) for s in self.labels) if len(self.labels) else tuple(str(k) for k in range(len(arr)))
        if len(labels) != len(arr):
            raise ValueError(f"labels: expected {len(arr)} labels, got {len(labels)}")
        if len(set(labels)) != len(labels):
            raise ValueError(f"labels: must be distinct, got {labels}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "sets", tuple(tuple(float(v) for v in row) for row in arr))
        object.__setattr__(self, "labels", labels)

    @property
    def n_sets(self) -> int:
        return len(self.sets)

    @cached_property
    def array(self) -> np.ndarray:
        """The sets as a read-only ``(n_sets, 3)`` array."""
        a = np.array(self.sets, dtype=np.float64)
        a.setflags(write=False)
        return a

    def index(self, label: str) -> int:
        """Position of the set named ``label``."""
        try:
            return self.labels.index(label)
        except ValueError:
            raise ValueError(f"label: {label!r} is not one of {self.labels}") from None

    def membership(self, x: npt.ArrayLike) -> np.ndarray:
        """Exact triangle memberships of ``x`` (any shape) -> ``(..., n_sets)``; no clipping."""
        x = np.asarray(x, dtype=np.float64)[..., None]
        return _trimf_np(x, self.array[:, 0], self.array[:, 1], self.array[:, 2])


def uniform_sets(labels: Sequence[str], lo: float = -1.0, hi: float = 1.0) -> FuzzyVariable:
    """Evenly spaced triangular partition of ``[lo, hi]``, one set per label.

    Peaks ``linspace(lo, hi, n)``; each triangle's feet are the neighbouring
    peaks, the two extreme sets are edge triangles ``(lo, lo, p_1)`` and
    ``(p_{n-2}, hi, hi)``.  Memberships sum to 1 everywhere on the universe.
    """
    if isinstance(labels, (str, bytes)) or not isinstance(labels, Sequence):
        raise ValueError(f"labels: expected a sequence of set names, got {labels!r}")
    labels = tuple(labels)
    if len(labels) < 2:
        raise ValueError(f"labels: a uniform partition needs at least 2 sets, got {len(labels)}")
    lo, hi = number("lo", lo), number("hi", hi)
    if not lo < hi:
        raise ValueError(f"lo, hi: the universe needs lo < hi, got lo={lo}, hi={hi}")
    p = np.linspace(lo, hi, len(labels))
    n = len(p)
    sets = [(p[max(k - 1, 0)], p[k], p[min(k + 1, n - 1)]) for k in range(n)]
    return FuzzyVariable(lo, hi, sets, labels)


def rule_table(table: Sequence, inputs: tuple[FuzzyVariable, ...], output: FuzzyVariable) -> np.ndarray:
    """Consequent indices of a label table: ``(n1, n2)`` for 2 inputs, ``(n1,)`` for 1.

    ``table`` is nested labels (rows = input 1) for two inputs; for one input
    either a sequence of output labels or of ``(input label, output label)`` pairs.
    """
    if not (isinstance(inputs, (tuple, list)) and len(inputs) in (1, 2)
            and all(isinstance(v, FuzzyVariable) for v in inputs)):
        raise ValueError(f"inputs: expected 1 or 2 FuzzyVariable, got {inputs!r}")
    if not isinstance(output, FuzzyVariable):
        raise ValueError(f"output: expected a FuzzyVariable, got {type(output).__name__}")
    if isinstance(table, (str, bytes)) or not isinstance(table, Sequence):
        raise ValueError(f"table: expected a nested sequence of output labels, got {table!r}")
    try:
        return _rule_indices(table, tuple(inputs), output)
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith("table:") else f"table: {msg}") from None


def _rule_indices(table: Sequence, inputs: tuple[FuzzyVariable, ...], output: FuzzyVariable) -> np.ndarray:
    if len(inputs) == 2:
        if len(table) != inputs[0].n_sets or any(len(r) != inputs[1].n_sets for r in table):
            raise ValueError(f"table: expected {inputs[0].n_sets} rows of {inputs[1].n_sets} labels")
        return np.array([[output.index(lab) for lab in r] for r in table], dtype=np.int64)
    out = np.full(inputs[0].n_sets, -1, dtype=np.int64)
    for k, entry in enumerate(table):
        if isinstance(entry, str):
            out[k] = output.index(entry)
        else:
            vin, wout = entry
            out[inputs[0].index(vin)] = output.index(wout)
    if np.any(out < 0) or len(table) != inputs[0].n_sets:
        raise ValueError(f"table: expected one rule for each of the {inputs[0].n_sets} input sets")
    return out


@dataclass(frozen=True)
class FuzzySystem:
    """A Mamdani fuzzy system with one or two inputs.  Immutable; validated on construction.

    inputs : tuple of 1 or 2 :class:`FuzzyVariable`
        The input universes (normalised units) and their sets.
    output : FuzzyVariable
        The output universe, sampled at ``n_out`` points, and its sets.
    rules : int array, shape ``(n1, n2)`` (2 inputs) or ``(n1,)`` (1 input)
        Consequent output-set index of the rule ``(set i of input 1, set j of input 2)``.
        Stored as nested tuples; :attr:`rule_array` is the read-only array.
    n_out : int
        Output samples, ``>= 3`` (skfuzzy-style discrete universe).
    in_scale : tuple of float, one per input, ``> 0`` (default: all 1)
        Input scaling: the FIS sees ``clip(x / in_scale, lo, hi)``.
    out_gain : float, ``> 0``
        Output gain: ``u = out_gain * centroid``.
    centroid : ``"sampled"`` or ``"upsampled"``
        ``skfuzzy.defuzz`` on the grid, or ``skfuzzy.control``'s cut-level-upsampled grid.
    name : str
    """

    inputs: tuple[FuzzyVariable, ...]
    output: FuzzyVariable
    rules: npt.ArrayLike
    n_out: int = 201
    in_scale: tuple[float, ...] | None = None
    out_gain: float = 1.0
    centroid: str = "sampled"
    name: str = field(default="fis", compare=False)

    def __post_init__(self) -> None:
        inputs = tuple(self.inputs) if isinstance(self.inputs, (tuple, list)) else (self.inputs,)
        if len(inputs) not in (1, 2) or not all(isinstance(v, FuzzyVariable) for v in inputs):
            raise ValueError(f"inputs: expected 1 or 2 FuzzyVariable, got {self.inputs!r}")
        if not isinstance(self.output, FuzzyVariable):
            raise ValueError(f"output: expected a FuzzyVariable, got {type(self.output).__name__}")
        object.__setattr__(self, "inputs", inputs)
        for k, v in enumerate(inputs):
            x = _coverage_gap(v)
            if x is not None:
                raise ValueError(f"inputs: the sets of input {k} do not cover its universe (no membership at x={x:g})")

        if (isinstance(self.n_out, bool) or not isinstance(self.n_out, (int, np.integer))
                or not 3 <= self.n_out <= FUZZY_MAX_GRID):
            raise ValueError(f"n_out: expected an integer in [3, {FUZZY_MAX_GRID}], got {self.n_out!r}")
        object.__setattr__(self, "n_out", int(self.n_out))

        raw = (1.0,) * len(inputs) if self.in_scale is None else self.in_scale
        scale = np.atleast_1d(np.asarray(raw, dtype=np.float64)) if _is_numeric(raw) else None
        if scale is None or scale.ndim != 1 or len(scale) != len(inputs):
            raise ValueError(f"in_scale: expected {len(inputs)} positive numbers, got {self.in_scale!r}")
        if not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"in_scale: scales must be finite and > 0, got {tuple(scale)}")
        object.__setattr__(self, "in_scale", tuple(float(s) for s in scale))
        object.__setattr__(self, "out_gain", number("out_gain", self.out_gain, positive=True, hi=MAX_GAIN))
        if not isinstance(self.centroid, str) or self.centroid not in _MODES:
            raise ValueError(f"centroid: expected one of {tuple(_MODES)}, got {self.centroid!r}")

        shape = tuple(v.n_sets for v in inputs)
        try:
            r = np.asarray(self.rules)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"rules: expected an integer array of shape {shape}") from exc
        if r.shape != shape:
            raise ValueError(f"rules: expected shape {shape} (sets of each input), got {r.shape}")
        integral = r.dtype.kind in "iu" or (r.dtype.kind == "f" and np.all(np.isfinite(r)) and np.all(r == np.round(r)))
        if not integral:
            raise ValueError(f"rules: expected integer output-set indices, got dtype {r.dtype}")
        r = r.astype(np.int64)
        if np.any((r < 0) | (r >= self.output.n_sets)):
            raise ValueError(f"rules: output-set indices must lie in [0, {self.output.n_sets - 1}], "
                             f"got {r.min()}..{r.max()}")
        object.__setattr__(self, "rules", _to_tuple(r))

        mf = self.output_memberships
        used = np.unique(r)
        empty = [int(k) for k in used if not np.any(mf[k] > 0)]
        if empty:
            raise ValueError(f"n_out: output sets {empty} have no positive sample on the {self.n_out}-point grid")

    # ------------------------------------------------------------------ derived arrays
    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @cached_property
    def rule_array(self) -> np.ndarray:
        """The rule table as a read-only int64 array."""
        a = np.array(self.rules, dtype=np.int64)
        a.setflags(write=False)
        return a

    @cached_property
    def universe(self) -> np.ndarray:
        """The output grid ``linspace(lo, hi, n_out)``, read-only."""
        y = np.linspace(self.output.lo, self.output.hi, self.n_out)
        y.setflags(write=False)
        return y

    @cached_property
    def output_memberships(self) -> np.ndarray:
        """``(n_o, n_out)`` output-set memberships on the grid (``skfuzzy.trimf``), read-only."""
        s = self.output.array
        mf = _trimf_np(self.universe[None, :], s[:, 0, None], s[:, 1, None], s[:, 2, None])
        mf.setflags(write=False)
        return mf

    @property
    def work_size(self) -> int:
        """Length of the scratch array of the compiled kernels: ``2 n_o + n2``."""
        return 2 * self.output.n_sets + (self.inputs[1].n_sets if self.n_inputs == 2 else 0)

    def new_work(self) -> np.ndarray:
        """A scratch array for :func:`fis_eval1` / :func:`fis_eval2` (allocate once, reuse)."""
        return np.zeros(self.work_size)

    def packed(self) -> np.ndarray:
        """The flat read-only float64 parameter array of the compiled kernels (layout: module docstring)."""
        return self._packed

    @cached_property
    def _packed(self) -> np.ndarray:
        v1 = self.inputs[0]
        v2 = self.inputs[1] if self.n_inputs == 2 else None
        n1, n2, no, m = v1.n_sets, (v2.n_sets if v2 else 0), self.output.n_sets, self.n_out
        mf = self.output_memberships
        spans = np.empty((no, 2))
        for k in range(no):
            pos = np.flatnonzero(mf[k] > 0)
            spans[k] = (pos[0], pos[-1]) if len(pos) else (m, -1)
        blocks = [v1.array.ravel(), v2.array.ravel() if v2 else np.empty(0),
                  self.rule_array.ravel().astype(np.float64), self.universe, mf.ravel(), spans.ravel()]
        offs = np.cumsum([_fk.HEADER] + [len(b) for b in blocks])
        head = np.zeros(_fk.HEADER)
        assert self.in_scale is not None  # __post_init__ replaced None by the default scales
        head[[_fk.N_IN, _fk.N1, _fk.N2, _fk.N_OUT_SETS, _fk.N_GRID, _fk.MODE]] = (
            self.n_inputs, n1, n2, no, m, _MODES[self.centroid])
        head[[_fk.IN_SCALE1, _fk.IN_SCALE2, _fk.OUT_GAIN]] = (
            self.in_scale[0], self.in_scale[1] if v2 else 1.0, self.out_gain)
        head[[_fk.LO1, _fk.HI1, _fk.LO2, _fk.HI2]] = (v1.lo, v1.hi, v2.lo if v2 else 0.0, v2.hi if v2 else 0.0)
        head[[_fk.OFF_SETS1, _fk.OFF_SETS2, _fk.OFF_RULES, _fk.OFF_GRID, _fk.OFF_MEMBERSHIPS, _fk.OFF_SPANS,
              _fk.TOTAL]] = offs
        p = np.concatenate([head, *blocks])
        p.setflags(write=False)
        return p

    @cached_property
    def output_bounds(self) -> tuple[float, float]:
        """``out_gain`` times the centroids of the lowest- and highest-peak output sets fired alone."""
        peaks = self.output.array[:, 1]
        mf = self.output_memberships
        lo, hi = (float(_centroid_np(self.universe, mf[k])) for k in (peaks.argmin(), peaks.argmax()))
        return self.out_gain * lo, self.out_gain * hi

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, x1: npt.ArrayLike, x2: npt.ArrayLike | None = None) -> np.ndarray:
        """Crisp output ``u`` for inputs of any (broadcastable) shape.

        x1, x2 : array-like, in the inputs' physical units (``x2`` only for 2 inputs)
            Scaled by ``1 / in_scale`` and clipped to the universes; ``+-inf``
            saturate, NaN raises ``ValueError``.
        Returns the broadcast shape as an array (a NumPy scalar for scalar input).
        """
        a = _as_input(x1, "x1")
        if self.n_inputs == 2:
            if x2 is None:
                raise ValueError("x2: this system has 2 inputs; pass x2")
            b = _as_input(x2, "x2")
            a, b = np.broadcast_arrays(a, b)
        else:
            if x2 is not None:
                raise ValueError("x2: this system has 1 input; x2 must be None")
            b = np.zeros_like(a)
        out = np.empty(a.shape)
        eval_batch(self._packed, np.ascontiguousarray(a).ravel(), np.ascontiguousarray(b).ravel(),
                    out.reshape(-1), self.new_work())
        return out[()]

    __call__ = evaluate

    def explain(self, x1: float, x2: float | None = None) -> dict:
        """Intermediate values of one evaluation (pure NumPy, independent of the kernels).

        Returns a dict: ``x`` (scaled, clipped inputs), ``memberships`` (one
        array per input), ``firing`` (same shape as the rule table), ``cuts``
        (per output set), ``universe`` and ``aggregated`` (the grid the centroid
        is taken on: the output grid, or the upsampled one), ``centroid``
        (normalised) and ``u`` (= out_gain * centroid).
        """
        xs = [x1] if self.n_inputs == 1 else [x1, x2]
        if self.n_inputs == 2 and x2 is None:
            raise ValueError("x2: this system has 2 inputs; pass x2")
        if self.n_inputs == 1 and x2 is not None:
            raise ValueError("x2: this system has 1 input; x2 must be None")
        xn, mus = [], []
        assert self.in_scale is not None  # __post_init__ replaced None by the default scales
        for k, (x, v, s) in enumerate(zip(xs, self.inputs, self.in_scale)):
            a = _as_input(x, f"x{k + 1}")
            if a.ndim:
                raise ValueError(f"x{k + 1}: explain takes a scalar, got shape {a.shape}")
            xc = min(max(float(a) / s, v.lo), v.hi)
            xn.append(xc)
            mus.append(v.membership(xc))
        firing = mus[0] if self.n_inputs == 1 else np.minimum.outer(mus[0], mus[1])
        cuts = np.zeros(self.output.n_sets)
        np.maximum.at(cuts, self.rule_array.ravel(), firing.ravel())
        y, mf = self.universe, self.output_memberships
        if self.centroid == "upsampled":
            extra = [_crossings_np(y, mf[k], cuts[k]) for k in range(len(cuts)) if cuts[k] > 0]
            y = np.union1d(y, np.concatenate(extra))
            mf = np.array([np.interp(y, self.universe, row) for row in mf])
        agg = np.max(np.minimum(cuts[:, None], mf), axis=0)
        c = float(_centroid_np(y, agg))
        return {"x": tuple(xn), "memberships": tuple(mus), "firing": firing, "cuts": cuts,
                "universe": y, "aggregated": agg, "centroid": c, "u": self.out_gain * c}


# ---------------------------------------------------------------------------- factories
def fuzzy_pd_system(e_scale: float, de_scale: float, out_gain: float, n_out: int = 201,
                    *, centroid: str = "sampled") -> FuzzySystem:
    """The fuzzy PD of paper §9.2: inputs ``e / e_scale`` and ``de / de_scale``, rules :data:`TAB1`.

    Five uniform sets NB..PB on ``[-1, 1]`` for e, de and the output;
    ``u = out_gain * FIS(clip(e / e_scale), clip(de / de_scale))``.
    """
    e_scale, de_scale = (number(k, x, lo=MIN_FUZZY_SCALE, hi=MAX_GAIN) for k, x in (("e_scale", e_scale),
                                                                                   ("de_scale", de_scale)))
    v = uniform_sets(PD_LABELS)
    return FuzzySystem(inputs=(v, v), output=v, rules=rule_table(TAB1, (v, v), v), n_out=n_out,
                       in_scale=(e_scale, de_scale), out_gain=out_gain, centroid=centroid, name="fuzzy-pd")


def fuzzy_smc_system(v_scale: float, out_gain: float, n_out: int = 201, *, centroid: str = "sampled") -> FuzzySystem:
    """The P-fuzzy sliding-mode controller of paper §9.3 per limb: input ``v``, rules :data:`TAB3`.

    Seven uniform sets NB..PB on ``[-1, 1]`` for v and the output w;
    ``w = out_gain * FIS(clip(v / v_scale))`` with ``v = de + lambda e``.
    """
    v_scale = number("v_scale", v_scale, lo=MIN_FUZZY_SCALE, hi=MAX_GAIN)
    v = uniform_sets(SMC_LABELS)
    return FuzzySystem(inputs=(v,), output=v, rules=rule_table(TAB3, (v,), v), n_out=n_out,
                       in_scale=(v_scale,), out_gain=out_gain, centroid=centroid, name="fuzzy-smc")


# ---------------------------------------------------------------------------- NumPy helpers
def _is_numeric(x) -> bool:
    try:
        np.asarray(x, dtype=np.float64)
        return True
    except (TypeError, ValueError):
        return False


def _to_tuple(a: np.ndarray):
    return tuple(int(v) for v in a) if a.ndim == 1 else tuple(tuple(int(v) for v in row) for row in a)


def _as_input(x, name: str) -> np.ndarray:
    try:
        if np.iscomplexobj(x):
            raise ValueError(f"{name}: expected real numbers, got complex values")
        if isinstance(x, (str, bytes)) or x is None:
            raise TypeError
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        if str(exc).startswith(f"{name}:"):
            raise
        raise ValueError(f"{name}: expected numbers, got {type(x).__name__}") from exc
    if np.isnan(a).any():
        raise ValueError(f"{name}: contains NaN at index {tuple(int(i) for i in np.argwhere(np.isnan(a))[0])}")
    return a


def _trimf_np(x, a, b, c):
    """``skfuzzy.trimf`` arithmetic, broadcast: 1 at the peak, linear inside, 0 outside."""
    with np.errstate(divide="ignore", invalid="ignore"):
        left = np.where((a < x) & (x < b), (x - a) / (b - a), 0.0)
        right = np.where((b < x) & (x < c), (c - x) / (c - b), 0.0)
    return np.where(x == b, 1.0, left + right)


def _coverage_gap(v: FuzzyVariable):
    """A point of ``[lo, hi]`` where every set of ``v`` is 0, or None.

    Between consecutive breakpoints each membership is linear and >= 0, so the
    maximum vanishes somewhere there only if it vanishes at an end or the middle.
    """
    s = v.array
    br = np.unique(np.clip(np.concatenate([s.ravel(), [v.lo, v.hi]]), v.lo, v.hi))
    probe = np.concatenate([br, 0.5 * (br[:-1] + br[1:])])
    top = v.membership(probe).max(axis=-1)
    bad = probe[top <= 0]
    return float(bad.min()) if len(bad) else None


def _crossings_np(y, mf, cut):
    """Where the sampled ``mf`` crosses ``cut`` (``skfuzzy``'s ``_interp_universe_fast``)."""
    idx = np.nonzero(np.diff(mf > cut if cut == 0.0 else mf >= cut))[0]
    return y[idx] + (cut - mf[idx]) * (y[idx + 1] - y[idx]) / (mf[idx + 1] - mf[idx])


def _centroid_np(x, m):
    """``skfuzzy.defuzz(x, m, 'centroid')``, vectorised (pairwise summation)."""
    x1, x2, y1, y2 = x[:-1], x[1:], m[:-1], m[1:]
    dx = x2 - x1
    keep = ~(((y1 == y2) & (y2 == 0.0)) | (x1 == x2))
    rect = y1 == y2
    up = (y1 == 0.0) & (y2 != 0.0)
    down = (y2 == 0.0) & (y1 != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        general = (2.0 / 3.0 * dx * (y2 + 0.5 * y1)) / (y1 + y2) + x1
    moment = np.select([rect, up, down], [0.5 * (x1 + x2), 2.0 / 3.0 * dx + x1, 1.0 / 3.0 * dx + x1], general)
    area = np.select([rect, up, down], [dx * y1, 0.5 * dx * y2, 0.5 * dx * y1], 0.5 * dx * (y1 + y2))
    return np.sum((moment * area)[keep]) / max(np.sum(area[keep]), _fk.CENTROID_EPS)
