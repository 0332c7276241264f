"""Compiled Mamdani inference on a packed fuzzy system (internal; the math: :mod:`parawrist.control.fuzzy`).

A system is one flat float64 array (integer fields stored as floats), built by
:meth:`parawrist.control.FuzzySystem.packed` with the header offsets named here::

    p[N_IN]        1 or 2 inputs            p[HI1]             hi1
    p[N1], p[N2]   sets of inputs 1, 2      p[LO2], p[HI2]     universe of input 2 (0 if one input)
    p[N_OUT_SETS]  output sets              p[OFF_SETS1]       offset of sets1
    p[N_GRID]      output samples M         p[OFF_SETS2]       offset of sets2
    p[MODE]        0 sampled, 1 upsampled   p[OFF_RULES]       offset of rules
    p[IN_SCALE1]   in_scale1                p[OFF_GRID]        offset of grid
    p[IN_SCALE2]   in_scale2 (1 if 1 input) p[OFF_MEMBERSHIPS] offset of output memberships
    p[OUT_GAIN]    out_gain                 p[OFF_SPANS]       offset of spans
    p[LO1]         lo1                      p[TOTAL]           total length
    sets1   (n1, 3)   triangles (left, peak, right) of input 1, row-major
    sets2   (n2, 3)   likewise for input 2 (empty if n_in == 1)
    rules   (n1, max(n2, 1))  consequent index of each rule, row-major
    grid    (M,)      the output universe samples
    O       (n_o, M)  output-set memberships on the grid, row-major
    spans   (n_o, 2)  first and last grid index where O_k > 0

Scratch ``work`` (float64, at least ``2 n_o + n2``, :attr:`FuzzySystem.work_size`): cuts, indices
of the fired sets, memberships of input 2.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import overload

from .jit import JIT, njit

N_IN, N1, N2, N_OUT_SETS, N_GRID, MODE = 0, 1, 2, 3, 4, 5
IN_SCALE1, IN_SCALE2, OUT_GAIN, LO1, HI1, LO2, HI2 = 6, 7, 8, 9, 10, 11, 12
OFF_SETS1, OFF_SETS2, OFF_RULES, OFF_GRID, OFF_MEMBERSHIPS, OFF_SPANS, TOTAL = 13, 14, 15, 16, 17, 18, 19
#: Length of the header (the offsets above).
HEADER = 20
#: Length of the scratch array the controllers give the engine (the paper's systems need 2 * 7 = 14).
FIS_WORK = 64
#: skfuzzy's guard against an empty aggregated area (float64 machine epsilon).
CENTROID_EPS = 2.220446049250313e-16


@njit
def _tri(x, a, b, c):
    """Exact triangle membership, ``skfuzzy.trimf`` arithmetic."""
    if x == b:
        return 1.0
    if a < x and x < b:
        return (x - a) / (b - a)
    if b < x and x < c:
        return (c - x) / (c - b)
    return 0.0


@njit
def _piece(x1, x2, y1, y2):
    """(moment * area, area) of one segment: ``skfuzzy.defuzzify.centroid``'s cases."""
    if (y1 == y2 and y2 == 0.0) or x1 == x2:
        return 0.0, 0.0
    if y1 == y2:
        moment = 0.5 * (x1 + x2)
        area = (x2 - x1) * y1
    elif y1 == 0.0 and y2 != 0.0:
        moment = 2.0 / 3.0 * (x2 - x1) + x1
        area = 0.5 * (x2 - x1) * y2
    elif y2 == 0.0 and y1 != 0.0:
        moment = 1.0 / 3.0 * (x2 - x1) + x1
        area = 0.5 * (x2 - x1) * y1
    else:
        moment = (2.0 / 3.0 * (x2 - x1) * (y2 + 0.5 * y1)) / (y1 + y2) + x1
        area = 0.5 * (x2 - x1) * (y1 + y2)
    return moment * area, area


@njit
def _agg_at(p, work, na, no, om, mm, m):
    """Aggregated membership ``max_k min(c_k, O_k[m])`` over the ``na`` fired sets (grid index ``m``)."""
    a = 0.0
    for q in range(na):
        k = int(work[no + q])
        v = min(work[k], p[om + k * mm + m])
        if v > a:
            a = v
    return a


@njit
def _relevant(p, work, na, no, sp, s, i1):
    """The fired sets that touch segment ``s`` (grid points ``s``, ``s + 1``) and how far that holds.

    Set ``k`` touches the segments ``lo_k - 1 .. hi_k`` of its span ``[lo_k, hi_k]``; the others have
    ``O_k = 0`` at both ends, so they add nothing to the aggregate there and never cross their cut.
    Returns ``(n, k0, k1, end)``: how many sets touch ``s``, the first two of them (``-1`` if fewer)
    and the first segment ``end <= i1`` from which the touching sets differ.
    """
    n = 0
    k0 = -1
    k1 = -1
    end = i1
    for q in range(na):
        k = int(work[no + q])
        first = int(p[sp + 2 * k]) - 1
        last = int(p[sp + 2 * k + 1])
        if first <= s and s <= last:
            if n == 0:
                k0 = k
            elif n == 1:
                k1 = k
            n += 1
            end = min(end, last + 1)
        elif first > s:
            end = min(end, first)
    return n, k0, k1, end


@njit
def _crossings(p, work, na, no, om, mm, i, xa, xb, ya, sm, sa):
    """skfuzzy.control's upsampling of segment ``i`` (``[xa, xb]``, aggregate ``ya`` at ``xa``): the points
    where a fired set's sampled membership crosses its cut, in increasing order, each with the pieces
    of the centroid up to it added to ``(sm, sa)``.  Returns ``(x, y, sm, sa)``: the last point inserted
    (``xa`` if none) and the aggregate there, and the sums."""
    cur = xa
    ycur = ya
    while True:
        t_best = xb
        for q in range(na):
            k = int(work[no + q])
            c = work[k]
            f0 = p[om + k * mm + i]
            f1 = p[om + k * mm + i + 1]
            if (f0 >= c) != (f1 >= c):
                t = xa + (c - f0) * (xb - xa) / (f1 - f0)
                if t > cur and t < t_best:
                    t_best = t
        if t_best >= xb:
            break
        yt = 0.0
        for q in range(na):
            k = int(work[no + q])
            f0 = p[om + k * mm + i]
            f1 = p[om + k * mm + i + 1]
            v = min(work[k], (f1 - f0) / (xb - xa) * (t_best - xa) + f0)
            if v > yt:
                yt = v
        dm, da = _piece(cur, t_best, ycur, yt)
        sm += dm
        sa += da
        cur = t_best
        ycur = yt
    return cur, ycur, sm, sa


@njit
def _centroid_sampled(p, work, na, no, mm, gr, om, sp, i0, i1):
    """``(sum moment * area, sum area)`` of the aggregate over the segments ``i0 .. i1 - 1``, in that order.

    Hand-written (the controllers' hot spot: one call per axis per control step): the segments are
    taken in runs that the same one or two fired sets touch (:func:`_relevant`), the aggregate of a
    run read from those sets alone; a run no set touches adds only exact zeros and is skipped (``sm``
    starts at +0.0 and is never -0.0, so adding +-0.0 leaves it unchanged); a run that three or more
    sets touch reads every fired set.  Every piece and every addition is the one the plain
    segment-by-segment loop makes, in the same order.  The innermost loop indexes with unsigned
    integers: numba then emits no negative-index wraparound there.
    """
    sm = 0.0
    sa = 0.0
    s = i0
    xa = p[gr + i0]
    ya = _agg_at(p, work, na, no, om, mm, i0)
    one = np.uint64(1)
    while s < i1:
        n, k0, k1, end = _relevant(p, work, na, no, sp, s, i1)
        if n == 0:  # y = 0 at both ends of every segment of the run: (0, 0) pieces
            xa = p[gr + end]
            ya = 0.0
        elif n <= 2:
            # a set that does not touch the run counts as cut 0 (min(0, O) = 0 adds nothing)
            c0 = work[k0]
            c1 = work[k1] if n == 2 else 0.0
            ux = np.uint64(gr)
            u0 = np.uint64(om + k0 * mm)
            u1 = np.uint64(om + k1 * mm) if n == 2 else u0
            for i in range(np.uint64(s) + one, np.uint64(end) + one):
                xb = p[ux + i]
                yb = 0.0
                v = min(c0, p[u0 + i])
                if v > yb:
                    yb = v
                v = min(c1, p[u1 + i])
                if v > yb:
                    yb = v
                dm, da = _piece(xa, xb, ya, yb)
                sm += dm
                sa += da
                xa = xb
                ya = yb
        else:
            for i in range(s, end):
                xb = p[gr + i + 1]
                yb = _agg_at(p, work, na, no, om, mm, i + 1)
                dm, da = _piece(xa, xb, ya, yb)
                sm += dm
                sa += da
                xa = xb
                ya = yb
        s = end
    return sm, sa


@njit
def _centroid_upsampled(p, work, na, no, mm, gr, om, sp, i0, i1):
    """:func:`_centroid_sampled` with skfuzzy.control's upsampling: a segment where a set that touches
    it crosses its cut gets the inserted points (:func:`_crossings`, over every fired set), the others
    none (a set that does not touch a segment is 0 at both its ends and crosses no cut there)."""
    sm = 0.0
    sa = 0.0
    s = i0
    xa = p[gr + i0]
    ya = _agg_at(p, work, na, no, om, mm, i0)
    while s < i1:
        n, k0, k1, end = _relevant(p, work, na, no, sp, s, i1)
        if n == 0:
            xa = p[gr + end]
            ya = 0.0
        elif n <= 2:
            c0 = work[k0]
            c1 = work[k1] if n == 2 else 0.0
            o0 = om + k0 * mm
            o1 = om + k1 * mm if n == 2 else o0
            for i in range(s, end):
                xb = p[gr + i + 1]
                f0a = p[o0 + i]
                f0b = p[o0 + i + 1]
                f1a = p[o1 + i]
                f1b = p[o1 + i + 1]
                yb = 0.0
                v = min(c0, f0b)
                if v > yb:
                    yb = v
                v = min(c1, f1b)
                if v > yb:
                    yb = v
                cur = xa
                ycur = ya
                if (f0a >= c0) != (f0b >= c0) or (f1a >= c1) != (f1b >= c1):
                    cur, ycur, sm, sa = _crossings(p, work, na, no, om, mm, i, xa, xb, ya, sm, sa)
                dm, da = _piece(cur, xb, ycur, yb)
                sm += dm
                sa += da
                xa = xb
                ya = yb
        else:
            for i in range(s, end):
                xb = p[gr + i + 1]
                yb = _agg_at(p, work, na, no, om, mm, i + 1)
                cur, ycur, sm, sa = _crossings(p, work, na, no, om, mm, i, xa, xb, ya, sm, sa)
                dm, da = _piece(cur, xb, ycur, yb)
                sm += dm
                sa += da
                xa = xb
                ya = yb
        s = end
    return sm, sa


@njit
def fis_eval2_kernel(p, x1, x2, work):
    """Crisp output of the packed system ``p`` at inputs ``(x1, x2)`` (physical units).

    p : (L,) float64 from :meth:`FuzzySystem.packed`; work : float64 scratch of at
    least :attr:`FuzzySystem.work_size`.  For a 1-input system ``x2`` is ignored.
    Assumes finite or infinite input (NaN gives an unspecified result); allocates nothing.
    """
    n_in = int(p[N_IN])
    n1 = int(p[N1])
    n2 = int(p[N2])
    no = int(p[N_OUT_SETS])
    mm = int(p[N_GRID])
    s1 = int(p[OFF_SETS1])
    s2 = int(p[OFF_SETS2])
    ru = int(p[OFF_RULES])
    gr = int(p[OFF_GRID])
    om = int(p[OFF_MEMBERSHIPS])
    sp = int(p[OFF_SPANS])
    for k in range(no):
        work[k] = 0.0
    # 1-4: scale, clip, fuzzify, fire, cut
    u1 = min(max(x1 / p[IN_SCALE1], p[LO1]), p[HI1])
    if n_in == 1:
        for i in range(n1):
            w = _tri(u1, p[s1 + 3 * i], p[s1 + 3 * i + 1], p[s1 + 3 * i + 2])
            k = int(p[ru + i])
            if w > work[k]:
                work[k] = w
    else:
        u2 = min(max(x2 / p[IN_SCALE2], p[LO2]), p[HI2])
        mu2 = 2 * no
        for j in range(n2):
            work[mu2 + j] = _tri(u2, p[s2 + 3 * j], p[s2 + 3 * j + 1], p[s2 + 3 * j + 2])
        for i in range(n1):
            m1 = _tri(u1, p[s1 + 3 * i], p[s1 + 3 * i + 1], p[s1 + 3 * i + 2])
            if m1 == 0.0:
                continue
            for j in range(n2):
                w = min(m1, work[mu2 + j])
                k = int(p[ru + i * n2 + j])
                if w > work[k]:
                    work[k] = w
    # fired sets and the grid range where the aggregate can be positive
    na = 0
    lo_m = mm
    hi_m = -1
    for k in range(no):
        if work[k] > 0.0:
            work[no + na] = k
            na += 1
            lo_m = min(lo_m, int(p[sp + 2 * k]))
            hi_m = max(hi_m, int(p[sp + 2 * k + 1]))
    if na == 0:
        return 0.0
    i0 = max(lo_m - 1, 0)
    i1 = min(hi_m + 1, mm - 1)
    # 5-6: aggregate and take the centroid segment by segment
    if p[MODE] != 0.0:
        sm, sa = _centroid_upsampled(p, work, na, no, mm, gr, om, sp, i0, i1)
    else:
        sm, sa = _centroid_sampled(p, work, na, no, mm, gr, om, sp, i0, i1)
    # 7: output gain
    return p[OUT_GAIN] * (sm / max(sa, CENTROID_EPS))


@njit
def fis_eval1_kernel(p, x, work):
    """Crisp output of the packed 1-input system ``p`` at ``x`` (see :func:`fis_eval2`)."""
    return fis_eval2_kernel(p, x, 0.0, work)


@njit
def eval_batch(p, x1, x2, out, work):
    """:func:`fis_eval2` at each ``(x1[n], x2[n])`` into ``out[n]``."""
    for n in range(x1.shape[0]):
        out[n] = fis_eval2_kernel(p, x1[n], x2[n], work)


# ---------------------------------------------------------------------------- the public entry points
def _check_packed(p, work, n_inputs):
    """Refuse, by name, a ``p`` that is not a packed system of ``n_inputs`` inputs or a short ``work``."""
    if not (isinstance(p, np.ndarray) and p.dtype == np.float64 and p.ndim == 1 and p.size > HEADER
            and p[TOTAL] == p.size and p[N_IN] == n_inputs and np.all(np.isfinite(p))):
        raise ValueError(f"p: expected the packed array of a {n_inputs}-input FuzzySystem (FuzzySystem.packed()), "
                         f"got {type(p).__name__} {getattr(p, 'shape', '')}")
    need = 2 * int(p[N_OUT_SETS]) + (int(p[N2]) if n_inputs == 2 else 0)
    if not (isinstance(work, np.ndarray) and work.dtype == np.float64 and work.ndim == 1 and work.size >= need
            and work.flags.writeable):
        raise ValueError(f"work: expected a writeable float64 scratch array of at least {need} entries "
                         f"(FuzzySystem.new_work()), got {type(work).__name__} {getattr(work, 'shape', '')}")


def _crisp(name, x):
    """A crisp input: a real number (+-inf saturates); NaN, bools, strings, complex refused by name."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)) or math.isnan(x):
        raise ValueError(f"{name}: expected a real number (not NaN), got {x!r}")
    return float(x)


def fis_eval2(p, x1, x2, work):
    """Crisp output of the packed 2-input system ``p`` (:meth:`FuzzySystem.packed`) at ``(x1, x2)``
    (physical units; +-inf saturate), using the scratch ``work`` (:meth:`FuzzySystem.new_work`).

    Called from Python it checks its arguments (``ValueError`` naming ``p``, ``x1``, ``x2`` or
    ``work``); called from numba code it is the unchecked kernel (:func:`fis_eval2_kernel`).
    """
    _check_packed(p, work, 2)
    return fis_eval2_kernel(p, _crisp("x1", x1), _crisp("x2", x2), work)


def fis_eval1(p, x, work):
    """Crisp output of the packed 1-input system ``p`` at ``x`` (see :func:`fis_eval2`)."""
    _check_packed(p, work, 1)
    return fis_eval1_kernel(p, _crisp("x", x), work)


@overload(fis_eval2, jit_options=JIT)  # type: ignore[arg-type]  # numba stubs name their own TypedDict
def _fis_eval2_compiled(p, x1, x2, work):
    return lambda p, x1, x2, work: fis_eval2_kernel(p, x1, x2, work)


@overload(fis_eval1, jit_options=JIT)  # type: ignore[arg-type]
def _fis_eval1_compiled(p, x, work):
    return lambda p, x, work: fis_eval1_kernel(p, x, work)
