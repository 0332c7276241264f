"""Fuzzy-engine benchmarks: the Tab. 1 fuzzy PD and the Tab. 3 sliding-mode FIS.

Evaluations per second of the compiled scalar kernel called from a numba loop
(how a compiled control loop uses it), of the vectorised ``FuzzySystem.evaluate``
on a batch, of one Python-level ``evaluate`` call, and of scikit-fuzzy's
``ControlSystemSimulation.compute`` per input (the reference; ratios against it).
The kernel is also timed per call at the inputs a tracking loop feeds it (normalised
errors of ~1e-3, where the most output sets fire), in both centroid modes.
"""

from __future__ import annotations

import warnings

import numba as nb
import numpy as np

from parawrist.control.fuzzy import (
    fis_eval1,
    fis_eval2,
    fuzzy_pd_system,
    fuzzy_smc_system,
)

from ._util import best_time, row


# not cached: a numba cache of a loop keeps the kernel it was compiled with, whatever _core/fuzzy.py says now
@nb.njit(nogil=True)
def _loop2(p, x1, x2, work):
    s = 0.0
    for n in range(x1.shape[0]):
        s += fis_eval2(p, x1[n], x2[n], work)
    return s


@nb.njit(nogil=True)
def _loop1(p, x, work):
    s = 0.0
    for n in range(x.shape[0]):
        s += fis_eval1(p, x[n], work)
    return s


def _skfuzzy_sim(system, labels):
    """The same rule base as a skfuzzy.control simulation, or None without skfuzzy."""
    try:
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl
    except ImportError:
        return None
    names = ["x1", "x2"][: system.n_inputs]
    y = np.asarray(system.universe)
    ants = []
    for name, var in zip(names, system.inputs):
        u = np.union1d(np.linspace(var.lo, var.hi, system.n_out), var.array.ravel())
        ant = ctrl.Antecedent(u, name)
        for lab, t in zip(var.labels, var.sets):
            ant[lab] = fuzz.trimf(u, list(t))
        ants.append(ant)
    con = ctrl.Consequent(y, "u", defuzzify_method="centroid")
    for lab, t in zip(system.output.labels, system.output.sets):
        con[lab] = fuzz.trimf(y, list(t))
    rules = []
    for idx in np.ndindex(system.rule_array.shape):
        ante = ants[0][labels[idx[0]]]
        if system.n_inputs == 2:
            ante = ante & ants[1][labels[idx[1]]]
        rules.append(ctrl.Rule(ante, con[system.output.labels[system.rule_array[idx]]]))
    # cache=False: a control loop never repeats an input exactly
    return names, ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def _section(rows, title, system, xs, labels, n_sk):
    p, work = system.packed(), system.new_work()
    n = len(xs[0])
    loop = (lambda: _loop2(p, xs[0], xs[1], work)) if system.n_inputs == 2 else (lambda: _loop1(p, xs[0], work))
    t_kernel = best_time(loop, repeat=3) / n
    t_batch = best_time(lambda: system.evaluate(*xs), repeat=3) / n
    one = [x[0] for x in xs]
    t_call = best_time(lambda: system.evaluate(*one))
    sk = _skfuzzy_sim(system, labels)
    t_sk = None
    if sk is not None:
        names, sim = sk

        def run_sk():
            for k in range(n_sk):
                for name, x, s in zip(names, xs, system.in_scale):
                    sim.input[name] = x[k] / s
                sim.compute()

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            t_sk = best_time(run_sk, repeat=3) / n_sk
    vs = "skfuzzy ControlSystemSimulation" if t_sk else ""
    ratio = (lambda t: t_sk / t) if t_sk else (lambda t: None)  # noqa: E731
    rows.append(row(f"{title}: compiled scalar kernel in a numba loop", 1 / t_kernel, "evals/s",
                    ratio=ratio(t_kernel), vs=vs))
    rows.append(row(f"{title}: evaluate(), batch of {n}", 1 / t_batch, "evals/s", ratio=ratio(t_batch), vs=vs))
    rows.append(row(f"{title}: evaluate(), one scalar call", 1 / t_call, "evals/s", ratio=ratio(t_call), vs=vs))
    if t_sk:
        rows.append(row(f"{title}: skfuzzy ControlSystemSimulation.compute", 1 / t_sk, "evals/s"))


def run(quick: bool = False) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    n = 20_000 if quick else 200_000
    n_sk = 20 if quick else 100
    pd = fuzzy_pd_system(0.2, 0.5, 3.0)
    smc = fuzzy_smc_system(0.3, 2.5)
    e, de = rng.uniform(-0.3, 0.3, n), rng.uniform(-0.75, 0.75, n)
    v = rng.uniform(-0.45, 0.45, n)
    _section(rows, "fuzzy PD (Tab. 1, 5x5 rules)", pd, (e, de), pd.inputs[0].labels, n_sk)
    _section(rows, "fuzzy SMC (Tab. 3, 7 rules)", smc, (v,), smc.inputs[0].labels, n_sk)
    _tracking(rows, rng, n)
    return rows


def _tracking(rows, rng, n):
    """ns per kernel call at tracking-size inputs (normalised, N(0, 1e-3)), as the controllers' systems
    (unit scales) see them in the closed loop, sampled and upsampled."""
    x1, x2 = rng.normal(0.0, 1e-3, n), rng.normal(0.0, 1e-3, n)
    for centroid in ("sampled", "upsampled"):
        pd = fuzzy_pd_system(1.0, 1.0, 1.0, centroid=centroid)
        smc = fuzzy_smc_system(1.0, 1.0, centroid=centroid)
        t2 = best_time(lambda pd=pd: _loop2(pd.packed(), x1, x2, pd.new_work()), repeat=3) / n
        t1 = best_time(lambda smc=smc: _loop1(smc.packed(), x1, smc.new_work()), repeat=3) / n
        rows.append(row(f"fuzzy PD kernel per call, tracking inputs, {centroid}", t2 * 1e9, "ns"))
        rows.append(row(f"fuzzy SMC kernel per call, tracking inputs, {centroid}", t1 * 1e9, "ns"))


if __name__ == "__main__":
    run()
