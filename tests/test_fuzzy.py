"""Mamdani fuzzy engine (paper §9.2 Tab. 1, §9.3 Tab. 3) against scikit-fuzzy.

Independent reference: scikit-fuzzy 0.5 (``skfuzzy``), both its primitives
(trimf, interp_membership, fmin/fmax, defuzz 'centroid') and its high-level
``skfuzzy.control`` API.  The latter inserts the cut-level crossings into the
output grid before the centroid, which our ``centroid="upsampled"`` reproduces;
the default ``"sampled"`` mode is ``defuzz`` on the plain grid (they differ by
~1e-4 at 201 samples).
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from parawrist.control.fuzzy import (
    PD_LABELS,
    SMC_LABELS,
    TAB1,
    TAB3,
    FuzzySystem,
    FuzzyVariable,
    fis_eval1,
    fis_eval2,
    fuzzy_pd_system,
    fuzzy_smc_system,
    rule_table,
    uniform_sets,
)

fuzz = pytest.importorskip("skfuzzy")

# skfuzzy.control 0.5 calls np.maximum(a, b, out) positionally (NumPy >= 2 deprecates it)
pytestmark = pytest.mark.filterwarnings("ignore:Passing more than 2 positional arguments:DeprecationWarning")

E_SCALE, DE_SCALE, PD_GAIN = 0.2, 0.5, 3.0
V_SCALE, SMC_GAIN = 0.3, 2.5


@pytest.fixture(scope="module")
def pd():
    return fuzzy_pd_system(E_SCALE, DE_SCALE, PD_GAIN)


@pytest.fixture(scope="module")
def smc():
    return fuzzy_smc_system(V_SCALE, SMC_GAIN)


def _universe(var: FuzzyVariable, n: int = 201) -> np.ndarray:
    """An antecedent universe holding every vertex, so interp_membership is the exact triangle."""
    return np.union1d(np.linspace(var.lo, var.hi, n), np.clip(var.array.ravel(), var.lo, var.hi))


# ---------------------------------------------------------------------------- skfuzzy references
def skfuzzy_primitives(system: FuzzySystem, *xs) -> np.ndarray:
    """Mamdani min/max/centroid with skfuzzy primitives, vectorised over the inputs."""
    y = np.linspace(system.output.lo, system.output.hi, system.n_out)
    out_mf = [fuzz.trimf(y, list(s)) for s in system.output.sets]
    mus = []
    for x, var, s in zip(xs, system.inputs, system.in_scale):
        xn = np.clip(np.asarray(x, float) / s, var.lo, var.hi)
        u = _universe(var)
        mus.append(np.stack([fuzz.interp_membership(u, fuzz.trimf(u, list(t)), xn) for t in var.sets], axis=-1))
    rules = system.rule_array
    agg = np.zeros((len(xs[0]), len(y)))
    for idx in np.ndindex(rules.shape):
        w = mus[0][:, idx[0]] if len(xs) == 1 else np.fmin(mus[0][:, idx[0]], mus[1][:, idx[1]])
        agg = np.fmax(agg, np.fmin(w[:, None], out_mf[rules[idx]][None, :]))
    return system.out_gain * np.array([fuzz.defuzz(y, a, "centroid") for a in agg])


def skfuzzy_control(system: FuzzySystem):
    """The same rule base in skfuzzy.control; returns f(*x) -> u."""
    from skfuzzy import control as ctrl

    y = np.asarray(system.universe)
    names = ["x1", "x2"][: system.n_inputs]
    ants = []
    for name, var in zip(names, system.inputs):
        ant = ctrl.Antecedent(_universe(var), name)
        for lab, t in zip(var.labels, var.sets):
            ant[lab] = fuzz.trimf(ant.universe, list(t))
        ants.append(ant)
    con = ctrl.Consequent(y, "u", defuzzify_method="centroid")
    for lab, t in zip(system.output.labels, system.output.sets):
        con[lab] = fuzz.trimf(y, list(t))
    rules = []
    for idx in np.ndindex(system.rule_array.shape):
        ante = ants[0][system.inputs[0].labels[idx[0]]]
        if system.n_inputs == 2:
            ante = ante & ants[1][system.inputs[1].labels[idx[1]]]
        rules.append(ctrl.Rule(ante, con[system.output.labels[system.rule_array[idx]]]))
    # cache=False: its result cache loses the output when a (clipped) input repeats
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), clip_to_bounds=True, cache=False)

    def f(*x):
        for name, xi, s in zip(names, x, system.in_scale):
            sim.input[name] = xi / s
        sim.compute()
        return system.out_gain * sim.output["u"]

    return f


def _random_inputs(rng, n, scale):
    # 1.5x the universe: about a third of the samples exercise the clipping
    return rng.uniform(-1.5, 1.5, n) * scale


# ---------------------------------------------------------------------------- rule bases
def test_tables_are_the_conventions():
    # docs/conventions.md "Fuzzy rule bases": second row read as "N"; PS -> PS.
    assert TAB1[1] == ("NB", "NB", "N", "Z", "P")
    assert dict(TAB3)["PS"] == "PS"
    assert [w for _, w in TAB3] == list(SMC_LABELS)
    # antisymmetric: TAB1[4-i][4-j] mirrors TAB1[i][j]
    r = rule_table(TAB1, (uniform_sets(PD_LABELS),) * 2, uniform_sets(PD_LABELS))
    assert np.array_equal(r[::-1, ::-1], 4 - r)


def test_uniform_sets():
    v = uniform_sets(("a", "b", "c", "d", "e"))
    assert v.sets[0] == (-1.0, -1.0, -0.5) and v.sets[2] == (-0.5, 0.0, 0.5) and v.sets[4] == (0.5, 1.0, 1.0)
    x = np.linspace(-1, 1, 1001)
    np.testing.assert_allclose(v.membership(x).sum(axis=-1), 1.0, atol=1e-15)
    y = np.linspace(-1, 1, 201)
    for t, m in zip(v.sets, v.membership(y).T):  # grid vertices: exactly skfuzzy.trimf
        np.testing.assert_array_equal(m, fuzz.trimf(y, list(t)))


# ---------------------------------------------------------------------------- agreement with skfuzzy
def test_pd_matches_skfuzzy_primitives(pd, rng):
    e = _random_inputs(rng, 10_000, E_SCALE)
    de = _random_inputs(rng, 10_000, DE_SCALE)
    ref = skfuzzy_primitives(pd, e, de)
    got = pd.evaluate(e, de)
    assert np.max(np.abs(got - ref)) < 1e-5 * PD_GAIN
    assert np.max(np.abs(got - ref)) < 1e-12  # same arithmetic in practice


def test_smc_matches_skfuzzy_primitives(smc, rng):
    v = _random_inputs(rng, 10_000, V_SCALE)
    ref = skfuzzy_primitives(smc, v)
    got = smc.evaluate(v)
    assert np.max(np.abs(got - ref)) < 1e-12


@pytest.mark.parametrize("which", ["pd", "smc"])
def test_matches_skfuzzy_control(which, rng):
    if which == "pd":
        up = fuzzy_pd_system(E_SCALE, DE_SCALE, PD_GAIN, centroid="upsampled")
        plain = fuzzy_pd_system(E_SCALE, DE_SCALE, PD_GAIN)
        xs = [_random_inputs(rng, 200, E_SCALE), _random_inputs(rng, 200, DE_SCALE)]
    else:
        up = fuzzy_smc_system(V_SCALE, SMC_GAIN, centroid="upsampled")
        plain = fuzzy_smc_system(V_SCALE, SMC_GAIN)
        xs = [_random_inputs(rng, 200, V_SCALE)]
    f = skfuzzy_control(up)
    ref = np.array([f(*x) for x in zip(*xs)])
    assert np.max(np.abs(up.evaluate(*xs) - ref)) < 1e-10
    # the plain-grid centroid differs from skfuzzy.control only by the upsampling
    diff = np.max(np.abs(plain.evaluate(*xs) - ref)) / up.out_gain
    assert 0 < diff < 1e-3


def test_random_rule_base_matches_skfuzzy(rng):
    # non-uniform partitions, shifted universes, a non-monotone table
    peaks1 = np.concatenate([[-2.0], np.sort(rng.uniform(-2, 1, 2)), [1.0]])
    peaks2 = np.concatenate([[0.0], np.sort(rng.uniform(0, 3, 1)), [3.0]])
    tri = lambda p: [(p[max(k - 1, 0)], p[k], p[min(k + 1, len(p) - 1)]) for k in range(len(p))]  # noqa: E731
    v1 = FuzzyVariable(-2.0, 1.0, tri(peaks1))
    v2 = FuzzyVariable(0.0, 3.0, tri(peaks2))
    outs = np.sort(rng.uniform(-1, 1, (5, 3)), axis=1)
    vo = FuzzyVariable(-1.0, 1.0, outs)
    rules = rng.integers(0, 5, (4, 3))
    for mode in ("sampled", "upsampled"):
        s = FuzzySystem((v1, v2), vo, rules, n_out=101, in_scale=(0.7, 1.3), out_gain=1.0, centroid=mode)
        x1 = rng.uniform(-3, 2, 300) * 0.7
        x2 = rng.uniform(-1, 4, 300) * 1.3
        if mode == "sampled":
            ref = skfuzzy_primitives(s, x1, x2)
        else:
            f = skfuzzy_control(s)
            ref = np.array([f(a, b) for a, b in zip(x1[:60], x2[:60])])
            x1, x2 = x1[:60], x2[:60]
        np.testing.assert_allclose(s.evaluate(x1, x2), ref, atol=1e-10, rtol=0)


# ---------------------------------------------------------------------------- kernels
@nb.njit(cache=True)
def _loop2(p, x1, x2, work):
    out = np.empty(x1.shape[0])
    for n in range(x1.shape[0]):
        out[n] = fis_eval2(p, x1[n], x2[n], work)
    return out


@nb.njit(cache=True)
def _loop1(p, x, work):
    out = np.empty(x.shape[0])
    for n in range(x.shape[0]):
        out[n] = fis_eval1(p, x[n], work)
    return out


@pytest.mark.parametrize("centroid", ["sampled", "upsampled"])
def test_scalar_kernel_equals_vectorised_and_numpy(centroid, rng):
    pd = fuzzy_pd_system(E_SCALE, DE_SCALE, PD_GAIN, centroid=centroid)
    smc = fuzzy_smc_system(V_SCALE, SMC_GAIN, centroid=centroid)
    e, de = _random_inputs(rng, 2000, E_SCALE), _random_inputs(rng, 2000, DE_SCALE)
    v = _random_inputs(rng, 2000, V_SCALE)
    k2 = _loop2(pd.packed(), e, de, pd.new_work())
    k1 = _loop1(smc.packed(), v, smc.new_work())
    np.testing.assert_allclose(k2, pd.evaluate(e, de), atol=1e-12, rtol=0)
    np.testing.assert_allclose(k1, smc.evaluate(v), atol=1e-12, rtol=0)
    # the pure-NumPy explain() path is a separate implementation
    np.testing.assert_allclose(k2[:200], [pd.explain(a, b)["u"] for a, b in zip(e[:200], de[:200])], atol=1e-12, rtol=0)
    np.testing.assert_allclose(k1[:200], [smc.explain(a)["u"] for a in v[:200]], atol=1e-12, rtol=0)


def test_evaluate_shapes_and_broadcasting(pd, smc):
    e = np.linspace(-0.3, 0.3, 12).reshape(3, 4)
    assert pd.evaluate(e, 0.1).shape == (3, 4)
    assert pd.evaluate(e[:, :1], np.zeros(4)).shape == (3, 4)
    assert np.ndim(pd.evaluate(0.1, 0.2)) == 0 and isinstance(pd.evaluate(0.1, 0.2), float)
    assert smc.evaluate(e).shape == (3, 4)
    assert pd.evaluate(np.zeros((0, 2)), 0.0).shape == (0, 2)
    np.testing.assert_array_equal(pd(e, 0.1), pd.evaluate(e, 0.1))
    # saturation: beyond the universe the output is that of the boundary
    assert pd.evaluate(10.0, -np.inf) == pd.evaluate(E_SCALE, -DE_SCALE)


def test_explain(pd):
    d = pd.explain(0.05, -0.1)  # normalised (0.25, -0.2)
    assert d["x"] == pytest.approx((0.25, -0.2))
    np.testing.assert_allclose(d["memberships"][0], [0, 0, 0.5, 0.5, 0])
    np.testing.assert_allclose(d["memberships"][1], [0, 0.4, 0.6, 0, 0])
    assert d["firing"].shape == (5, 5) and d["firing"].max() == pytest.approx(0.5)
    # fired rules: (Z,N)->N 0.4, (Z,Z)->Z 0.5, (P,N)->Z 0.4, (P,Z)->P 0.5
    np.testing.assert_allclose(d["cuts"], [0, 0.4, 0.5, 0.5, 0])
    assert d["u"] == pytest.approx(pd.evaluate(0.05, -0.1), abs=1e-12)
    assert d["aggregated"].shape == d["universe"].shape == (201,)


# ---------------------------------------------------------------------------- properties
def test_odd_and_zero_at_zero(pd, smc, rng):
    assert abs(pd.evaluate(0.0, 0.0)) < 1e-12 and abs(smc.evaluate(0.0)) < 1e-12
    e, de = _random_inputs(rng, 5000, E_SCALE), _random_inputs(rng, 5000, DE_SCALE)
    np.testing.assert_allclose(pd.evaluate(-e, -de), -pd.evaluate(e, de), atol=1e-12, rtol=0)
    v = _random_inputs(rng, 5000, V_SCALE)
    np.testing.assert_allclose(smc.evaluate(-v), -smc.evaluate(v), atol=1e-12, rtol=0)


@pytest.mark.parametrize("centroid", ["sampled", "upsampled"])
def test_monotone_and_bounded(centroid):
    pd = fuzzy_pd_system(1.0, 1.0, 1.0, centroid=centroid)
    smc = fuzzy_smc_system(1.0, 1.0, centroid=centroid)
    g = np.linspace(-1.1, 1.1, 221)
    u = pd.evaluate(g[:, None], g[None, :])
    # largest fall along e (axis 0) and along de (axis 1): running maximum minus value
    fall = lambda a, ax: (np.maximum.accumulate(a, axis=ax) - a).max()  # noqa: E731
    # monotone on the central square |e|, |de| <= 0.5 ...
    c = np.abs(g) <= 0.5 + 1e-9
    assert fall(u[c][:, c], 0) <= 1e-12 and fall(u[c][:, c], 1) <= 1e-12
    # ... but not in the cells where 3-4 rules share PB / NB (module docstring)
    assert 0.04 < fall(u, 0) < 0.05 and 0.04 < fall(u, 1) < 0.05
    np.testing.assert_allclose(u, u.T, atol=1e-12)  # Tab. 1 is symmetric in (e, de)
    w = smc.evaluate(np.linspace(-1.1, 1.1, 4001))
    assert np.diff(w).min() >= -1e-12
    for s, vals in ((pd, u), (smc, w)):
        lo, hi = s.output_bounds
        assert lo == pytest.approx(-hi, abs=1e-12)
        assert vals.min() >= lo - 1e-12 and vals.max() <= hi + 1e-12
        # the bounds are reached: only the extreme set fires
        assert vals.min() == pytest.approx(lo, abs=1e-12) and vals.max() == pytest.approx(hi, abs=1e-12)
    # edge triangles (-1, -1, -1/2) and (-1, -1, -2/3): centroid a third of the width in
    assert pd.output_bounds[0] == pytest.approx(-1 + 1 / 6, abs=1e-12)  # 0.5 is on the grid
    assert smc.output_bounds[0] == pytest.approx(-1 + 1 / 9, abs=1e-4)  # -2/3 is not


def test_pd_non_monotone_cells_are_in_skfuzzy_too(pd):
    # de = 0.93 (normalised): rules (Z,P)->P, (Z,PB)->PB, (P,P)->PB, (P,PB)->PB;
    # the PB cut max(min(Z_e, PB_de), min(P_e, PB_de)) is lowest at e = 0.25
    e = np.array([0.02, 0.12, 0.25]) * E_SCALE
    de = np.full(3, 0.93 * DE_SCALE)
    ref = skfuzzy_primitives(pd, e, de)
    assert ref[0] > ref[1] > ref[2] and ref[0] - ref[2] > 0.04 * PD_GAIN
    np.testing.assert_allclose(pd.evaluate(e, de), ref, atol=1e-12, rtol=0)
    # de = 1: only PB fires, cut max(P_e, PB_e) is lowest at e = 0.75, back to 1 at e = 1
    e = np.array([0.5, 0.75, 1.0]) * E_SCALE
    ref = skfuzzy_primitives(pd, e, np.full(3, DE_SCALE))
    assert ref[0] == pytest.approx(ref[2], abs=1e-12) and ref[1] < ref[0] - 0.02 * PD_GAIN


def test_packed_layout(pd, smc):
    p = pd.packed()
    assert not p.flags.writeable and p.dtype == np.float64
    assert tuple(p[:6]) == (2, 5, 5, 5, 201, 0)
    assert tuple(p[6:9]) == (E_SCALE, DE_SCALE, PD_GAIN)
    assert p[19] == len(p)
    o = int(p[15])
    np.testing.assert_array_equal(p[o:o + 25].reshape(5, 5), pd.rule_array)
    g = int(p[16])
    np.testing.assert_array_equal(p[g:g + 201], np.linspace(-1, 1, 201))
    q = smc.packed()
    assert tuple(q[:5]) == (1, 7, 0, 7, 201)
    assert pd.work_size == 2 * 5 + 5 and smc.work_size == 2 * 7


# ---------------------------------------------------------------------------- bad input
def test_bad_parameters():
    v = uniform_sets(PD_LABELS)
    r = rule_table(TAB1, (v, v), v)
    with pytest.raises(ValueError, match="lo, hi"):
        FuzzyVariable(1.0, 1.0, [(0.5, 1.0, 1.0)])
    with pytest.raises(ValueError, match="lo, hi"):
        uniform_sets(PD_LABELS, lo=1.0, hi=-1.0)
    with pytest.raises(ValueError, match="sets"):
        FuzzyVariable(-1.0, 1.0, [(-1.0, 0.5, 0.0)])  # peak > right
    with pytest.raises(ValueError, match="sets"):
        FuzzyVariable(-1.0, 1.0, [(0.3, 0.3, 0.3)])  # zero width
    with pytest.raises(ValueError, match="labels"):
        FuzzyVariable(-1.0, 1.0, [(-1, -1, 1), (-1, 1, 1)], ("a", "a"))
    with pytest.raises(ValueError, match="inputs"):  # a hole in (-0.2, 0.2)
        FuzzySystem((FuzzyVariable(-1, 1, [(-1, -1, -0.2), (0.2, 1, 1)]),), v, [0, 4])
    with pytest.raises(ValueError, match="rules"):
        FuzzySystem((v, v), v, r + 1)
    with pytest.raises(ValueError, match="rules"):
        FuzzySystem((v, v), v, r - 1)
    with pytest.raises(ValueError, match="rules"):
        FuzzySystem((v, v), v, r[:4])
    with pytest.raises(ValueError, match="n_out"):
        fuzzy_pd_system(1, 1, 1, n_out=2)
    with pytest.raises(ValueError, match="n_out"):
        fuzzy_pd_system(1, 1, 1, n_out=10.0)
    with pytest.raises(ValueError, match="e_scale"):
        fuzzy_pd_system(0.0, 1, 1)
    with pytest.raises(ValueError, match="v_scale"):
        fuzzy_smc_system(-1.0, 1)
    with pytest.raises(ValueError, match="in_scale"):
        FuzzySystem((v, v), v, r, in_scale=(1.0,))
    with pytest.raises(ValueError, match="out_gain"):
        fuzzy_pd_system(1, 1, 0.0)
    with pytest.raises(ValueError, match="out_gain"):
        fuzzy_smc_system(1, float("nan"))
    with pytest.raises(ValueError, match="centroid"):
        fuzzy_pd_system(1, 1, 1, centroid="bisector")
    with pytest.raises(ValueError, match="label"):
        rule_table([["NB"] * 5] * 4 + [["XX"] * 5], (v, v), v)


def test_bad_inputs(pd, smc):
    with pytest.raises(ValueError, match="x1"):
        pd.evaluate(np.nan, 0.0)
    with pytest.raises(ValueError, match="x2"):
        pd.evaluate([0.0, 0.1], [0.0, np.nan])
    with pytest.raises(ValueError, match="x2"):
        pd.evaluate(0.1)
    with pytest.raises(ValueError, match="x2"):
        smc.evaluate(0.1, 0.2)
    with pytest.raises(ValueError, match="x1"):
        smc.evaluate("abc")
    with pytest.raises(ValueError, match="x1"):
        smc.explain(np.nan)
    with pytest.raises(ValueError, match="x1"):
        smc.explain([0.1, 0.2])


def test_immutable(pd):
    with pytest.raises(AttributeError):
        pd.out_gain = 2.0
    with pytest.raises(ValueError):
        pd.universe[0] = 0.0
    with pytest.raises(ValueError):
        pd.packed()[0] = 0.0
    same = fuzzy_pd_system(E_SCALE, DE_SCALE, PD_GAIN)
    assert pd == same and hash(pd) == hash(same)
