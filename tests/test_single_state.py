"""One state per call (issue 12): the single-state fast paths against the batched paths.

Each public function answers one state with one compiled call (``parawrist._core.single``); these
tests check that it answers exactly what the batched path answers for the same states (bit for bit
where both run the same kernel: ik, jacobian, feasible, fk, forward_dynamics; to rounding where the
batched path is NumPy: inverse_dynamics, mass_matrix; to the Newton tolerance for fk_all), on
seeded random states of the presets and of modified designs, and that the fast path still refuses
bad input with the checked path's errors.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

import parawrist as pw
from parawrist.dynamics import mass_model
from parawrist.errors import NoAssemblyError, SingularPoseError, UnreachableError

N = 300  # states per design and function

DESIGNS = {
    "paper-initial": pw.Design.preset("paper-initial"),
    "paper-optimized": pw.Design.preset("paper-optimized"),
    "paper-fk-example": pw.Design.preset("paper-fk-example"),
    "inverted": pw.Design.preset("paper-optimized", gravity=(0.0, 0.0, 9.81)),
    "modified": pw.Design.preset("paper-optimized").replace(payload_mass=2.0, payload_com=(0.01, -0.02, 0.08),
                                                           gravity=(1.0, -2.0, 9.81), delta=0.3, max_force=60.0),
}


def _states(design: pw.Design, seed: int, n: int = N, spread: float = 0.35):
    """``n`` seeded orientations inside the stroke, with rates, accelerations and forces."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-spread, spread, (8 * n, 3))
    q = q[pw.feasible(design, q).stroke][:n]
    assert len(q) == n
    return q, rng.normal(0.0, 1.0, q.shape), rng.normal(0.0, 3.0, q.shape), rng.normal(0.0, 30.0, q.shape)


def _forms(x: np.ndarray):
    """The same (3,) input as a float64 array, a list and a tuple of Python floats."""
    return x.copy(), x.tolist(), tuple(x.tolist())


@pytest.mark.parametrize("name", list(DESIGNS))
def test_kinematics_bit_identical_to_the_batch(name):
    d = DESIGNS[name]
    q, *_ = _states(d, 1)
    legs, J, feas = pw.ik(d, q), pw.jacobian(d, q), pw.feasible(d, q)
    for k in range(N):
        for x in _forms(q[k]):
            assert np.array_equal(pw.ik(d, x), legs[k])
            assert np.array_equal(pw.jacobian(d, x), J[k])
        f = pw.feasible(d, q[k])
        for field in ("ok", "stroke", "joint_angle", "collision", "clearance"):
            got, want = getattr(f, field), getattr(feas, field)[k]
            assert isinstance(got, np.ndarray) and got.shape == () and got.dtype == want.dtype
            assert got == want, field


@pytest.mark.parametrize("name", list(DESIGNS))
def test_feasible_over_the_whole_box_bit_identical(name):
    """Infeasible poses too (collisions, joint angles): the lazy single result equals the batch."""
    d = DESIGNS[name]
    q = np.random.default_rng(2).uniform(-1.2, 1.2, (N, 3))
    feas = pw.feasible(d, q)
    assert 0 < feas.ok.sum() < N  # both answers occur
    for k in range(N):
        f = pw.feasible(d, tuple(q[k].tolist()))
        assert (f.ok, f.stroke, f.joint_angle, f.collision, f.clearance) == (
            feas.ok[k], feas.stroke[k], feas.joint_angle[k], feas.collision[k], feas.clearance[k])


def test_the_lazy_feasibility_result_behaves_like_the_eager_one():
    d = DESIGNS["paper-optimized"]
    q = np.array([0.1, -0.05, 0.2])
    f = pw.feasible(d, q)
    ref = pw.feasible(d, q[None])
    eager = pw.workspace.Feasibility(**{k: v.reshape(()) for k, v in dataclasses.asdict(ref).items()})
    assert repr(f) == repr(eager) and f == eager
    assert pickle.loads(pickle.dumps(f)) == eager
    assert dataclasses.asdict(pw.feasible(d, q)) == dataclasses.asdict(eager)
    assert dataclasses.replace(pw.feasible(d, q), ok=np.array(False)).ok == np.array(False)
    assert f.summary() == {"ok": 1.0, "stroke": 1.0, "joint_angle": 1.0, "collision": 1.0}
    with pytest.raises(AttributeError):
        _ = f.not_a_field
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.ok = np.array(False)  # type: ignore[misc]


@pytest.mark.parametrize("name", list(DESIGNS))
def test_forward_dynamics_bit_identical_to_the_batch(name):
    d = DESIGNS[name]
    q, qd, _, tau = _states(d, 3)
    bodies = mass_model(d).scaled(1.3, 0.8)
    for limits in (False, True):
        ref = pw.forward_dynamics(d, q, qd, tau, limits=limits)
        ref_b = pw.forward_dynamics(d, q, qd, tau, limits=limits, bodies=bodies)
        for k in range(N):
            for x, v, t in zip(_forms(q[k]), _forms(qd[k]), _forms(tau[k])):
                assert np.array_equal(pw.forward_dynamics(d, x, v, t, limits=limits), ref[k])
            assert np.array_equal(pw.forward_dynamics(d, q[k], qd[k], tau[k], limits=limits, bodies=bodies), ref_b[k])
    assert not np.allclose(ref, ref_b)  # the bodies reach the kernel


@pytest.mark.parametrize("name", list(DESIGNS))
def test_inverse_dynamics_agrees_with_the_batch_to_rounding(name):
    """The batch is NumPy term by term (Eq. 6-14, LAPACK solve); the kernel solves
    ``J^T tau = M_w w_dot + h_w``.  They differ by rounding amplified by the condition of J:
    ``|d tau| <= 1e-14 max|tau| / inverse_condition``, so within 1e-13 relative for ic >= 0.1."""
    d = DESIGNS[name]
    q, qd, qdd, _ = _states(d, 4)
    bodies = mass_model(d).scaled(0.7)
    ic = pw.inverse_condition(d, q)
    for b in (None, bodies):
        ref = pw.inverse_dynamics(d, q, qd, qdd, bodies=b)
        one = np.array([pw.inverse_dynamics(d, x, v, a, bodies=b) for x, v, a in zip(q, qd, qdd)])
        rel = np.abs(one - ref).max(axis=1) / np.abs(ref).max(axis=1)
        assert np.all(rel * ic <= 1e-14), (rel * ic).max()
        assert np.all(rel[ic >= 0.1] <= 1e-13)
        assert np.all(rel <= 1e-11)
    # and the round trip through the (bit-identical) forward dynamics
    tau = np.array([pw.inverse_dynamics(d, x, v, a) for x, v, a in zip(q, qd, qdd)])
    back = np.array([pw.forward_dynamics(d, x, v, t) for x, v, t in zip(q, qd, tau)])
    np.testing.assert_allclose(back, qdd, atol=1e-8 * np.abs(qdd).max())


@pytest.mark.parametrize("name", list(DESIGNS))
def test_mass_matrix_agrees_with_the_batch_to_rounding(name):
    """The batch is NumPy (``E^T M_w E`` by matmul); the kernel sums the same terms in another
    order: within 1e-13 of the largest entry (measured: under 1e-15)."""
    d = DESIGNS[name]
    q, *_ = _states(d, 5, spread=1.0)
    for b in (None, mass_model(d).scaled(2.0, 0.5)):
        ref = pw.mass_matrix(d, q, bodies=b)
        one = np.array([pw.mass_matrix(d, tuple(x.tolist()), bodies=b) for x in q])
        rel = np.abs(one - ref).max(axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))
        assert rel.max() <= 1e-13


@pytest.mark.parametrize("name", list(DESIGNS))
def test_fk_bit_identical_to_the_batch(name):
    d = DESIGNS[name]
    q, *_ = _states(d, 6)
    legs = pw.ik(d, q)
    guess = q + np.radians(2.0) * np.random.default_rng(6).standard_normal(q.shape)
    ref = pw.fk(d, legs, guess)
    for k in range(N):
        for x, g in zip(_forms(legs[k]), _forms(guess[k])):
            r = pw.fk(d, x, g)
            assert np.array_equal(r.q, ref.q[k]) and not r.q.flags.writeable
            assert (r.converged, r.iterations, r.residual, r.fallback, r.ambiguous) == (
                ref.converged[k], ref.iterations[k], ref.residual[k], ref.fallback[k], False)
            assert type(r.iterations) is np.int64 and type(r.residual) is np.float64 and type(r.converged) is np.bool_


@pytest.mark.parametrize("name", list(DESIGNS))
def test_fk_all_agrees_with_the_batch(name):
    """The same elimination, roots (the same LAPACK) and Newton polish; only the 16-point DFT is
    summed directly instead of by pocketfft.  A 1-ulp change of the coefficients moves about 1 % of
    the polished modes by more than 1e-13 rad (the polish stops at the 1e-12 m leg tolerance), so:
    the same number of modes everywhere, 95 % of the leg sets within 1e-13 rad, all within 1e-10."""
    d = DESIGNS[name]
    rng = np.random.default_rng(7)
    legs = np.vstack([pw.ik(d, rng.uniform(-0.6, 0.6, (N, 3))), rng.uniform(0.15, 0.35, (N // 3, 3))])
    ref = pw.fk_all_batch(d, legs)
    assert (ref.count == 0).any() and (ref.count >= 2).any()
    err = []
    for k in range(len(legs)):
        if ref.count[k] == 0:
            with pytest.raises(NoAssemblyError):
                pw.fk_all(d, legs[k])
            continue
        modes = pw.fk_all(d, tuple(legs[k].tolist()))
        assert modes.shape == (ref.count[k], 3) and modes.flags.writeable and modes.base is None
        err.append(np.abs(modes - ref.modes(k)).max())
        np.testing.assert_allclose(pw.ik(d, modes), np.broadcast_to(legs[k], modes.shape), rtol=0, atol=1e-12)
    err = np.array(err)
    assert err.max() <= 1e-10 and np.mean(err <= 1e-13) >= 0.95


def test_one_state_is_one_compiled_call(monkeypatch):
    """Valid single states never reach the checked path (its checks are replaced by traps here)."""
    import parawrist.dynamics.model as model
    import parawrist.kinematics.forward.local as local
    import parawrist.kinematics.inverse as inverse
    import parawrist.workspace.feasibility as feasibility

    def trap(*args, **kwargs):
        raise AssertionError("the checked path was taken")

    d = DESIGNS["modified"]
    q, qd, qdd, tau = (x[0] for x in _states(d, 8, n=1))
    for mod, name in ((model, "check_state"), (inverse, "as_angles"), (feasibility, "as_angles"),
                      (local, "as_legs"), (model, "inverse_dynamics_wrenches")):
        monkeypatch.setattr(mod, name, trap)
    pw.forward_dynamics(d, q, qd, tau)
    pw.inverse_dynamics(d, q, qd, qdd)
    pw.mass_matrix(d, q)
    pw.ik(d, q)
    pw.jacobian(d, q.tolist())
    pw.feasible(d, q)
    pw.fk(d, pw.ik(d, q), q)


D = DESIGNS["paper-optimized"]
Q = np.array([0.1, -0.05, 0.2])
QD = np.array([0.3, -0.2, 0.1])


@pytest.mark.parametrize(("call", "error", "names"), [
    (lambda: pw.ik(D, np.array([np.nan, 0.0, 0.0])), ValueError, "q"),
    (lambda: pw.jacobian(D, [0.1, math.inf, 0.2]), ValueError, "q"),
    (lambda: pw.feasible(D, np.array([0.1, -math.inf, 0.2])), ValueError, "q"),
    (lambda: pw.forward_dynamics(D, Q, QD, np.array([1e13, 0.0, 0.0])), ValueError, "tau"),
    (lambda: pw.forward_dynamics(D, Q, np.array([2e6, 0.0, 0.0]), QD), ValueError, "qd"),
    (lambda: pw.forward_dynamics(D, np.array([0.0, math.pi / 2, 0.0]), QD, QD), SingularPoseError, "q"),
    (lambda: pw.forward_dynamics(D, np.array([0.0, 0.9, 0.0]), QD, QD), UnreachableError, "q"),
    (lambda: pw.forward_dynamics(D, Q, QD, QD, limits=1), ValueError, "limits"),
    (lambda: pw.forward_dynamics(D, Q, QD, QD, bodies="x"), TypeError, "bodies"),
    (lambda: pw.inverse_dynamics(D, Q, QD, np.array([1e13, 0.0, 0.0])), ValueError, "qdd"),
    (lambda: pw.inverse_dynamics(D, np.zeros(3), QD, QD), SingularPoseError, "singular"),  # home: delta = 0
    (lambda: pw.inverse_dynamics(D, np.array([0.0, 0.9, 0.0]), QD, QD), UnreachableError, "q"),
    (lambda: pw.mass_matrix(D, np.array([0.0, -math.pi / 2, 0.0])), SingularPoseError, "q"),
    (lambda: pw.mass_matrix(D, [0.1, 0.2, math.nan]), ValueError, "q"),
    (lambda: pw.fk(D, np.array([-0.25, 0.25, 0.25]), Q), ValueError, "legs"),
    (lambda: pw.fk(D, pw.ik(D, Q), np.array([1e7, 0.0, 0.0])), ValueError, "guess"),
    (lambda: pw.fk_all(D, np.array([0.25, math.nan, 0.25])), ValueError, "legs"),
    (lambda: pw.fk_all(D, np.array([0.2, 0.2, 0.2])), NoAssemblyError, "no real assembly"),
    (lambda: pw.ik(None, Q), TypeError, "design"),
    (lambda: pw.forward_dynamics(None, Q, QD, QD), TypeError, "design"),
])
def test_the_fast_path_refuses_what_the_checked_path_refuses(call, error, names):
    with pytest.raises(error, match=names):
        call()


def test_other_inputs_take_the_checked_path_with_the_same_answer():
    """Other inputs give the same numbers: read-only and strided arrays (which the fast path takes as
    they are), lists of NumPy scalars and of ints (which take the checked path), np.bool_ flags."""
    d = DESIGNS["inverted"]
    q, qd, _, tau = (x[0] for x in _states(d, 9, n=1))
    ref = pw.forward_dynamics(d, q[None], qd[None], tau[None], limits=True)[0]
    ro = q.copy()
    ro.setflags(write=False)
    strided = np.repeat(q, 2)[::2]
    for x in (ro, strided, [np.float64(v) for v in q]):
        np.testing.assert_array_equal(pw.forward_dynamics(d, x, qd, tau, limits=True), ref)  # the fast path
        np.testing.assert_array_equal(pw.forward_dynamics(d, x, qd, tau, limits=np.True_), ref)  # the checked one
    assert np.array_equal(pw.ik(d, [0, 0, 0]), pw.ik(d, np.zeros(3)))
    assert np.array_equal(pw.jacobian(d, ro), pw.jacobian(d, q[None])[0])
