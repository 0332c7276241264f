"""The single-solve path of ``pw.fk`` (issue 12): the scalar Newton kernel, the stack work buffer, the cheap result.

``newton_so3`` keeps its iterate in scalars; it must give the bits the array primitives
(``legs.leg_jacobian``, ``so3.solve3``, ``so3.cayley_left``) give, which a plain-Python
transcription of the array version, run on the primitives' own Python sources, checks here.
"""

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

import parawrist as pw
from parawrist._core import newton
from parawrist._core.layout import MAX_ITER, MAX_STEP, MU0, SING_TOL, TOL
from parawrist._core.legs import leg_jacobian
from parawrist._core.so3 import cayley_left, euler_to_matrix, solve3
from parawrist.kinematics.forward.result import FKResult
from parawrist.tolerances import MAX_GUESS, MAX_LEG

_lj, _solve3, _cayley = leg_jacobian.py_func, solve3.py_func, cayley_left.py_func


def _newton_reference(R, target, geom, opt, W):
    """The array form of ``newton_so3`` (before it moved to scalars), on the primitives' Python code."""
    a, b, p = geom[0:3], geom[3:6], geom[6]
    tol, max_iter, max_step = opt[TOL], int(opt[MAX_ITER]), opt[MAX_STEP]
    sing_tol, mu0 = opt[SING_TOL], opt[MU0]
    r, g, dphi, rn = W[0], W[1], W[2], W[3]
    J, A, Rn, Jn = W[4:7], W[7:10], W[10:13], W[13:16]
    rp2 = 0.0
    for i in range(3):
        rp2 = max(rp2, b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2])
    rp3 = float(rp2) ** 1.5
    mu_base = mu0 * rp2
    mu = 0.0
    it = 0

    def residual(Rx, rx, Jx):
        _lj(Rx, a, b, p, Jx, rx)
        for i in range(3):
            rx[i] -= target[i]

    residual(R, r, J)
    res = max(abs(r[0]), abs(r[1]), abs(r[2]))
    res2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    while res > tol and it < max_iter:
        it += 1
        if mu == 0.0:
            g[:] = -r
            det = _solve3(J, g, dphi)
            if abs(det) < sing_tol * rp3:
                mu = mu_base
        if mu > 0.0:
            for i in range(3):
                g[i] = -(J[0, i] * r[0] + J[1, i] * r[1] + J[2, i] * r[2])
                for j in range(3):
                    A[i, j] = J[0, i] * J[0, j] + J[1, i] * J[1, j] + J[2, i] * J[2, j]
                A[i, i] += mu
            det = _solve3(A, g, dphi)
            if det == 0.0:
                mu *= 10.0
                continue
        nrm = math.sqrt(dphi[0] * dphi[0] + dphi[1] * dphi[1] + dphi[2] * dphi[2])
        if nrm > max_step:
            dphi *= max_step / nrm
        _cayley(dphi[0], dphi[1], dphi[2], R, Rn)
        residual(Rn, rn, Jn)
        new_res = max(abs(rn[0]), abs(rn[1]), abs(rn[2]))
        new_res2 = rn[0] * rn[0] + rn[1] * rn[1] + rn[2] * rn[2]
        if new_res2 < res2 or new_res <= tol:
            r[:], R[:], J[:] = rn, Rn, Jn
            res, res2 = new_res, new_res2
            if mu > 0.0:
                mu *= 0.1
                if mu < 1e-3 * mu_base:
                    mu = 0.0
        elif mu == 0.0:
            mu = mu_base
        else:
            mu *= 10.0
    return bool(res <= tol), it, float(res)


#: Newton near and far from singular poses, damped steps (``sing_tol`` 0.5 takes them at most poses), capped
#: steps; one or two iterations stop before Newton's self-correction hides a rounding difference.
_OPTIONS = [pw.NewtonOptions(), pw.NewtonOptions(max_iter=3), pw.NewtonOptions(sing_tol=0.5),
            pw.NewtonOptions(max_step=0.05, mu0=1e-2), pw.NewtonOptions(tol=1e-15, max_iter=8),
            pw.NewtonOptions(max_iter=1), pw.NewtonOptions(max_iter=2, sing_tol=0.5)]


@pytest.mark.parametrize("k", range(len(_OPTIONS)))
def test_scalar_newton_gives_the_bits_of_the_array_primitives(k, optimized):
    rng = np.random.default_rng(k)
    opt, geom = _OPTIONS[k].packed, optimized.packed_geometry
    q = rng.uniform(-0.8, 0.8, (60, 3))
    legs = pw.ik(optimized, q)
    legs[:6] *= rng.uniform(0.5, 2.0, (6, 1))  # no assembly: the damped steps run to max_iter
    guess = q + rng.choice([0.01, 0.3, 1.0], (60, 1)) * rng.standard_normal((60, 3))
    for j in range(len(q)):
        R1 = np.empty((3, 3))
        euler_to_matrix.py_func(*guess[j], R1)
        R2 = R1.copy()
        W1, W2 = np.zeros((newton.NEWTON_WORK_ROWS, 3)), np.zeros((newton.NEWTON_WORK_ROWS, 3))
        got = newton.newton_so3(R1, legs[j], geom, opt, W1)
        want = _newton_reference(R2, legs[j], geom, opt, W2)
        assert got == want, j
        assert np.array_equal(R1, R2), j
        for rows in (slice(0, 1), slice(2, 3), slice(4, 7)):  # r, the last step, J: what callers read
            assert np.array_equal(W1[rows], W2[rows]), (j, rows)


def test_kernel_on_the_stack_is_the_batch_kernel(optimized):
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.7, 0.7, (300, 3))
    legs = pw.ik(optimized, q)
    legs[:20] *= 1.7  # no assembly: status 1 from the single kernel
    guess = q + 0.3 * rng.standard_normal(q.shape)
    for o in (pw.NewtonOptions(), pw.NewtonOptions(max_iter=4, sing_tol=0.5)):
        n = len(q)
        qb, conv, iters, resid = np.empty((n, 3)), np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n)
        newton.fk_batch(legs, guess, optimized.packed_geometry, o.packed, qb, conv, iters, resid)
        for k in range(n):
            qk = np.empty(3)
            status, it, res = newton.fk_one_checked(legs[k], guess[k], optimized.packed_geometry, o.packed, qk)
            assert (status, it, res) == (0 if conv[k] else 1, iters[k], resid[k])
            assert np.array_equal(qk, qb[k])


@pytest.mark.parametrize("bad", [[MAX_LEG * 2, 0.25, 0.25], [0.25, np.inf, 0.25], [0.25, 0.25, 0.0],
                                 [0.25, np.nan, 0.25]])
def test_kernel_sends_legs_outside_the_checked_range_back(optimized, bad):
    q = np.full(3, 7.0)
    status, _, _ = newton.fk_one_checked(np.array(bad), np.zeros(3), optimized.packed_geometry,
                                         pw.NewtonOptions().packed, q)
    assert status == -1 and np.all(q == 7.0)  # nothing written
    with pytest.raises(ValueError, match="legs"):
        pw.fk(optimized, np.array(bad), np.zeros(3))


def test_kernel_sends_a_guess_beyond_the_bound_back(optimized):
    legs = pw.ik(optimized, np.zeros(3))
    for g in ([MAX_GUESS * 2, 0.0, 0.0], [0.0, np.nan, 0.0]):
        status, _, _ = newton.fk_one_checked(legs, np.array(g), optimized.packed_geometry, pw.NewtonOptions().packed,
                                             np.empty(3))
        assert status == -1


def test_single_result_is_a_complete_fkresult(optimized):
    q = np.array([0.1, -0.2, 0.3])
    r = pw.fk(optimized, pw.ik(optimized, q), q + 0.01)  # the compiled path: the shared fields come from the class
    full = FKResult(q=r.q.copy(), converged=np.True_, iterations=r.iterations, residual=r.residual,
                    fallback=np.False_, reason="converged")
    assert repr(r) == repr(full)
    assert [type(getattr(r, f.name)) for f in dataclasses.fields(FKResult)] == [
        type(getattr(full, f.name)) for f in dataclasses.fields(FKResult)]
    assert r.converged and not r.fallback and not r.ambiguous and r.reason == "converged"
    assert not r.q.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.converged = np.False_  # type: ignore[misc]
    for other in (pickle.loads(pickle.dumps(r)), copy.copy(r), copy.deepcopy(r), dataclasses.replace(r)):
        assert repr(other) == repr(r)
    assert dataclasses.asdict(r).keys() == dataclasses.asdict(full).keys()
    np.testing.assert_array_equal(dataclasses.replace(r, q=np.zeros(3)).q, np.zeros(3))


def test_constructed_results_keep_their_own_fields():
    r = FKResult(q=np.zeros((2, 3)), converged=np.array([True, False]), iterations=np.array([3, 50]),
                 residual=np.array([0.0, 1e-3]), fallback=np.array([False, False]), reason="1 of 2 solves did not converge")
    assert r.converged.tolist() == [True, False] and r.reason.startswith("1 of 2")
    assert r.ambiguous.shape == (2,) and not r.ambiguous.any()  # the default None is still filled in
    one = FKResult(q=np.zeros(3), converged=np.False_, iterations=np.int64(50), residual=np.float64(1e-3),
                   fallback=np.False_, reason="did not converge")
    assert not one.converged and one.reason == "did not converge" and one.ambiguous is np.False_
