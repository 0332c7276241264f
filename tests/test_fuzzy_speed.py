"""The fast Mamdani kernel (``parawrist._core.fuzzy``) is bit-identical to the plain one it replaced.

The reference below is the kernel as it was before the speed-up, kept verbatim: every segment of
the output grid range, the aggregate read from every fired set at every grid point, and in the
upsampled mode the crossing search over every fired set in every segment.  The fast kernel visits
runs of segments touched by one or two sets and searches crossings only where one of them crosses
its cut; these tests compare the two with ``==`` on the float bits (not to a tolerance) for the
paper's systems (Tab. 1 fuzzy PD, Tab. 3 fuzzy SMC) in both centroid modes, and for random rule
bases with overlapping and gapped output sets.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from parawrist._core.fuzzy import (
    CENTROID_EPS,
    FIS_WORK,
    HI1,
    HI2,
    IN_SCALE1,
    IN_SCALE2,
    LO1,
    LO2,
    MODE,
    N1,
    N2,
    N_GRID,
    N_IN,
    N_OUT_SETS,
    OFF_GRID,
    OFF_MEMBERSHIPS,
    OFF_RULES,
    OFF_SETS1,
    OFF_SETS2,
    OFF_SPANS,
    OUT_GAIN,
    eval_batch,
    fis_eval1,
    fis_eval2,
)
from parawrist.control.fuzzy import FuzzySystem, FuzzyVariable, fuzzy_pd_system, fuzzy_smc_system


# ---------------------------------------------------------------------------- the reference kernel
@nb.njit(cache=True)
def _ref_tri(x, a, b, c):
    if x == b:
        return 1.0
    if a < x and x < b:
        return (x - a) / (b - a)
    if b < x and x < c:
        return (c - x) / (c - b)
    return 0.0


@nb.njit(cache=True)
def _ref_piece(x1, x2, y1, y2):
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


@nb.njit(cache=True)
def _ref_agg_at(p, work, na, no, om, mm, m):
    a = 0.0
    for q in range(na):
        k = int(work[no + q])
        v = min(work[k], p[om + k * mm + m])
        if v > a:
            a = v
    return a


@nb.njit(cache=True)
def _ref_eval2(p, x1, x2, work):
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
    u1 = min(max(x1 / p[IN_SCALE1], p[LO1]), p[HI1])
    if n_in == 1:
        for i in range(n1):
            w = _ref_tri(u1, p[s1 + 3 * i], p[s1 + 3 * i + 1], p[s1 + 3 * i + 2])
            k = int(p[ru + i])
            if w > work[k]:
                work[k] = w
    else:
        u2 = min(max(x2 / p[IN_SCALE2], p[LO2]), p[HI2])
        mu2 = 2 * no
        for j in range(n2):
            work[mu2 + j] = _ref_tri(u2, p[s2 + 3 * j], p[s2 + 3 * j + 1], p[s2 + 3 * j + 2])
        for i in range(n1):
            m1 = _ref_tri(u1, p[s1 + 3 * i], p[s1 + 3 * i + 1], p[s1 + 3 * i + 2])
            if m1 == 0.0:
                continue
            for j in range(n2):
                w = min(m1, work[mu2 + j])
                k = int(p[ru + i * n2 + j])
                if w > work[k]:
                    work[k] = w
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
    sm = 0.0
    sa = 0.0
    ya = _ref_agg_at(p, work, na, no, om, mm, i0)
    upsample = p[MODE] != 0.0
    for i in range(i0, i1):
        xa = p[gr + i]
        xb = p[gr + i + 1]
        yb = _ref_agg_at(p, work, na, no, om, mm, i + 1)
        cur = xa
        ycur = ya
        if upsample:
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
                dm, da = _ref_piece(cur, t_best, ycur, yt)
                sm += dm
                sa += da
                cur = t_best
                ycur = yt
        dm, da = _ref_piece(cur, xb, ycur, yb)
        sm += dm
        sa += da
        ya = yb
    return p[OUT_GAIN] * (sm / max(sa, CENTROID_EPS))


@nb.njit(cache=True)
def _ref_batch(p, x1, x2, out):
    """The reference kernel at every ``(x1[n], x2[n])``."""
    work = np.zeros(64)
    for n in range(x1.shape[0]):
        out[n] = _ref_eval2(p, x1[n], x2[n], work)


def _assert_bit_identical(system: FuzzySystem, x1: np.ndarray, x2: np.ndarray) -> None:
    # the kernel under test runs through eval_batch, compiled in parawrist._core.fuzzy itself: a numba
    # cache here (of a loop calling it) would keep the kernel of the day it was written
    x1, x2 = np.ascontiguousarray(x1, dtype=float), np.ascontiguousarray(x2, dtype=float)
    ref, new = np.empty(x1.size), np.empty(x1.size)
    p = system.packed()
    _ref_batch(p, x1, x2, ref)
    eval_batch(p, x1, x2, new, np.zeros(FIS_WORK))
    bad = np.flatnonzero(ref.view(np.int64) != new.view(np.int64))
    assert bad.size == 0, (f"{system.name} ({system.centroid}, n_out={system.n_out}): {bad.size} of {x1.size} differ, "
                           f"e.g. x = ({x1[bad[0]]!r}, {x2[bad[0]]!r}): {ref[bad[0]]!r} != {new[bad[0]]!r}")
    # the public entry points: the vectorised evaluate and the checked scalar call
    np.testing.assert_array_equal(system.evaluate(x1[:2000], x2[:2000] if system.n_inputs == 2 else None), new[:2000])
    one = fis_eval2(p, x1[0], x2[0], system.new_work()) if system.n_inputs == 2 else fis_eval1(p, x1[0], system.new_work())
    assert one == new[0]


def _edge_inputs() -> np.ndarray:
    """Set peaks and feet of the 5- and 7-set partitions, cuts that equal grid memberships (k / 24,
    k / 60), the universe's ends and beyond, +-inf, neighbours of breakpoints, subnormals."""
    base = np.concatenate([np.arange(-30, 31) / 24.0, np.arange(-66, 67) / 60.0, [1 / 3, -1 / 3, 2 / 3, -2 / 3],
                           [1.5, -1.5, 1e300, -1e300, np.inf, -np.inf, 5e-324, -5e-324, 1e-300, -1e-300, 1e-4, -1e-4]])
    near = np.concatenate([np.nextafter(base, np.inf), np.nextafter(base, -np.inf)])
    near = near[np.isfinite(near)]
    return np.unique(np.concatenate([base, near, [0.0]]))


def _inputs(rng, n: int, *, all_pairs: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``n`` uniform pairs over 1.2x the universe, n / 10 of the size a tracking loop feeds (|x| ~ 1e-3),
    and every pair of edge inputs (``all_pairs``; else each edge input with a few others)."""
    e = _edge_inputs()
    if all_pairs:
        g1, g2 = np.meshgrid(e, e)
    else:
        g1 = np.concatenate([e, e, e, e])
        g2 = np.concatenate([e, rng.permutation(e), np.zeros_like(e), np.full_like(e, 0.5)])
    x1 = np.concatenate([rng.uniform(-1.2, 1.2, n), rng.normal(0.0, 1e-3, n // 10), g1.ravel()])
    x2 = np.concatenate([rng.uniform(-1.2, 1.2, n), rng.normal(0.0, 1e-3, n // 10), g2.ravel()])
    return x1, x2


@pytest.mark.parametrize("centroid", ["sampled", "upsampled"])
@pytest.mark.parametrize("which", ["pd", "smc"])
def test_paper_systems_bit_identical_on_a_million_inputs(which, centroid):
    rng = np.random.default_rng(20240611)
    system = (fuzzy_pd_system(1.0, 1.0, 1.0, centroid=centroid) if which == "pd"
              else fuzzy_smc_system(1.0, 1.0, centroid=centroid))
    x1, x2 = _inputs(rng, 1_000_000)
    _assert_bit_identical(system, x1, x2 if which == "pd" else np.zeros_like(x1))
    # the scales and the gain are applied outside the grid walk: once with the controllers' kind of scales
    scaled = (fuzzy_pd_system(0.3, 36.0, 91.86, centroid=centroid) if which == "pd"
              else fuzzy_smc_system(36.0, 92.28, centroid=centroid))
    _assert_bit_identical(scaled, x1[:100_000] * 0.3, x2[:100_000] * 36.0)


@pytest.mark.parametrize("n_out", [5, 7, 8, 13, 51, 200, 1001])
@pytest.mark.parametrize("centroid", ["sampled", "upsampled"])
def test_paper_systems_bit_identical_on_other_grids(n_out, centroid):
    rng = np.random.default_rng(n_out)
    x1, x2 = _inputs(rng, 50_000, all_pairs=False)
    _assert_bit_identical(fuzzy_pd_system(1.0, 1.0, 1.0, n_out=n_out, centroid=centroid), x1, x2)
    _assert_bit_identical(fuzzy_smc_system(1.0, 1.0, n_out=n_out, centroid=centroid), x1, np.zeros_like(x1))


def _random_variable(rng, n: int, *, cover: bool) -> FuzzyVariable:
    sets = []
    for _ in range(n):
        t = np.sort(rng.uniform(-1.0, 1.0, 3))
        if rng.random() < 0.2:
            t[1] = t[0]
        elif rng.random() < 0.2:
            t[1] = t[2]
        sets.append(tuple(t))
    if cover:  # edge sets at both ends and one spanning the universe: no hole
        sets += [(-1.0, -1.0, rng.uniform(-0.5, 1.0)), (rng.uniform(-1.0, 0.5), 1.0, 1.0), (-1.0, 0.0, 1.0)]
    return FuzzyVariable(-1.0, 1.0, sets)


def _span_structure(system: FuzzySystem) -> tuple[int, bool]:
    """Most output sets positive at one grid point, and whether the union of their supports has a gap."""
    pos = system.output_memberships > 0
    count = pos.sum(axis=0)
    covered = np.flatnonzero(count)
    return int(count.max()), bool(covered.size and np.any(count[covered[0]:covered[-1] + 1] == 0))


def test_random_rule_bases_bit_identical():
    rng = np.random.default_rng(7)
    seen_overlap3 = seen_gap = 0
    made = 0
    while made < 60:
        n_in = 1 + made % 2
        centroid = ("sampled", "upsampled")[(made // 2) % 2]
        inputs = tuple(_random_variable(rng, int(rng.integers(1, 5)), cover=True) for _ in range(n_in))
        output = _random_variable(rng, int(rng.integers(2, 8)), cover=False)
        rules = rng.integers(0, output.n_sets, tuple(v.n_sets for v in inputs))
        try:
            system = FuzzySystem(inputs, output, rules, n_out=int(rng.integers(3, 400)), centroid=centroid)
        except ValueError:  # an output set with no positive sample on a coarse grid
            continue
        made += 1
        most, gap = _span_structure(system)
        seen_overlap3 += most >= 3
        seen_gap += gap
        x1 = np.concatenate([rng.uniform(-1.2, 1.2, 20_000), _edge_inputs()])
        x2 = rng.permutation(np.concatenate([rng.uniform(-1.2, 1.2, 20_000), _edge_inputs()]))
        _assert_bit_identical(system, x1, x2 if n_in == 2 else np.zeros_like(x1))
    # the runs touched by three or more sets, and the runs between disjoint supports, were exercised
    assert seen_overlap3 >= 10 and seen_gap >= 5, (seen_overlap3, seen_gap)
