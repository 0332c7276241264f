"""Forward kinematics: local Newton, all assembly modes (degree-8 polynomial), the geometric scan."""

import numpy as np
import pytest
from scipy.optimize import fsolve

import parawrist as pw
from parawrist.kinematics.forward.geometric import fk_geometric
from parawrist.rotations import rotation_angle


def _poses(rng, n, span=0.6):
    return rng.uniform(-span, span, (n, 3))


def _same_rotation(q1, q2, tol=1e-9):
    return rotation_angle(pw.rotation(q1), pw.rotation(q2)) < tol


# ---------------------------------------------------------------- local
def test_single_pose_result_types_do_not_depend_on_the_path(optimized):
    q = np.array([0.1, -0.2, 0.3])
    legs = pw.ik(optimized, q)
    fast = pw.fk(optimized, legs, q + 0.01)  # the compiled single-solve path
    batched = pw.fk(optimized, legs, (q + 0.01).astype(np.float32))  # not float64: the checked path
    fallback = pw.fk(optimized, legs, q + 0.2, options=pw.NewtonOptions(max_iter=1))  # the all-modes fallback
    for r in (fast, batched, fallback):
        assert r.q.shape == (3,) and not r.q.flags.writeable
        assert [type(x) for x in (r.converged, r.iterations, r.residual, r.fallback)] == [
            np.bool_, np.int64, np.float64, np.bool_]
        assert r.converged and r.residual.shape == () and r.iterations.max() >= 1
    assert fallback.fallback and not fast.fallback
    np.testing.assert_allclose(batched.q, fast.q, atol=1e-9)


def test_local_fk_after_ik(optimized, rng):
    # Away from the singular surface (where two modes meet and a guess may sit in the other's basin).
    q = _poses(rng, 2000)
    q = q[pw.inverse_condition(optimized, q) > 0.05][:500]
    legs = pw.ik(optimized, q)
    r = pw.fk(optimized, legs, q + rng.normal(0, 0.01, q.shape))
    assert r.converged.all() and not r.fallback.any()
    assert r.residual.max() <= 1e-12
    np.testing.assert_allclose(r.q, q, atol=1e-9)
    np.testing.assert_allclose(pw.ik(optimized, r.q), legs, atol=1e-12)
    assert r.iterations.max() <= 6  # quadratic convergence from a 1 deg guess
    assert r.reason == "converged"


def test_local_fk_batch_shape_and_broadcast(optimized, rng):
    q = _poses(rng, 12).reshape(3, 4, 3)
    r = pw.fk(optimized, pw.ik(optimized, q), q[0, 0])  # one guess for all
    assert r.q.shape == (3, 4, 3) and r.converged.shape == (3, 4)
    single = pw.fk(optimized, pw.ik(optimized, q[1, 2]), q[0, 0])
    np.testing.assert_allclose(single.q, r.q[1, 2], atol=1e-12)


def test_tracking_crosses_the_singular_surface_on_its_branch(optimized):
    # This sweep crosses det J = 0 (inverse condition ~6e-4 at step 65), where the two
    # modes meet: the extrapolating tracker must stay on the true branch throughout.
    t = np.linspace(0, 1, 400)
    q = np.column_stack([0.2 * np.sin(2 * np.pi * t) + 0.05, 0.3 * t - 0.1, 0.6 * np.sin(np.pi * t) - 0.3])
    assert pw.inverse_condition(optimized, q).min() < 1e-3
    legs = pw.ik(optimized, q)
    r = pw.fk_track(optimized, legs, q[0])
    assert r.converged.all() and r.q.shape == (400, 3)
    np.testing.assert_allclose(r.q, q, atol=1e-9)
    # the same solves one by one from the extrapolated guess agree
    k = 200
    one = pw.fk(optimized, legs[k], 2 * r.q[k - 1] - r.q[k - 2])
    np.testing.assert_allclose(one.q, r.q[k], atol=1e-12)
    with pytest.raises(ValueError, match="legs"):
        pw.fk_track(optimized, legs[0], q[0])


# ---------------------------------------------------------------- tracking: the ambiguous flag
def _straight(qa, qb, n):
    """(n + 1, 3): a straight path, sample 0 one step before qa (q_prev)."""
    s = np.linspace(-1.0 / n, 1.0, n + 1)[:, None]
    return np.asarray(qa, float) + s * (np.asarray(qb, float) - np.asarray(qa, float))


def test_tracking_flags_the_crossing_and_stays_on_its_branch(optimized):
    # The sweep of the test above crosses det J = 0 near step 65: flagged there, nowhere far away.
    t = np.linspace(0, 1, 400)
    q = np.column_stack([0.2 * np.sin(2 * np.pi * t) + 0.05, 0.3 * t - 0.1, 0.6 * np.sin(np.pi * t) - 0.3])
    r = pw.fk_track(optimized, pw.ik(optimized, q), q[0])
    np.testing.assert_allclose(r.q, q, atol=1e-9)
    amb = r.ambiguous
    assert amb.shape == (400,) and amb.dtype == np.bool_ and not amb.flags.writeable
    m = np.abs(pw.singularity_measure(optimized, q))
    k = int(np.argmin(m))
    assert amb[k - 2: k + 3].all()  # the steps around the crossing
    assert not amb[m > 0.05].any()  # never where det J / rp^3 is large
    assert "ambiguous" in r.reason


def test_tracking_far_from_singular_never_flags():
    # delta = 0.3: home is regular (det J / rp^3 = 0.32), the nearest other mode far away.
    d = pw.Design.preset("paper-optimized", delta=0.3)
    t = np.linspace(0, 1, 300)[:, None]
    q = 0.1 * np.hstack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) - 1.0, np.sin(4 * np.pi * t)])
    assert np.abs(pw.singularity_measure(d, q)).min() > 0.1
    for q_prev in (None, q[0] - (q[1] - q[0])):
        r = pw.fk_track(d, pw.ik(d, q), q[0], q_prev=q_prev)
        assert not r.ambiguous.any() and r.reason == "converged"
        np.testing.assert_allclose(r.q, q, atol=1e-9)


def test_tracking_issue_example_with_and_without_its_history(optimized):
    # Issue 9: [0.16, -0.24, -0.02] -> [0.38, 0.03, -0.35] rad in 200 steps, starting 1e-3 from det J = 0.
    path = _straight([0.16, -0.24, -0.02], [0.38, 0.03, -0.35], 200)
    legs = pw.ik(optimized, path[1:])
    with_history = pw.fk_track(optimized, legs, path[1], q_prev=path[0])
    assert rotation_angle(pw.rotation(with_history.q), pw.rotation(path[1:])).max() < 1e-9
    assert with_history.ambiguous[:3].any()  # another mode is within reach at the start
    at_rest = pw.fk_track(optimized, legs, path[1])  # no motion known: the branch is a guess ...
    first_wrong = np.flatnonzero(rotation_angle(pw.rotation(at_rest.q), pw.rotation(path[1:])) > 1e-3)
    assert first_wrong.size == 0 or at_rest.ambiguous[: first_wrong[0] + 1].any()  # ... and said so


def test_tracking_from_rest_on_the_singular_line_is_flagged(optimized):
    # Home is singular for delta = 0: without q_prev nothing tells the modes apart, so the start is flagged.
    q = np.linspace([0.0, 0.0, 0.0], [0.05, 0.1, 0.08], 50)
    r = pw.fk_track(optimized, pw.ik(optimized, q), q[0])
    assert r.ambiguous[:2].all()
    assert r.converged.all()


def test_fk_never_flags_ambiguous(optimized):
    q = np.array([0.0, 0.1, 0.0])  # on the singular line
    legs = pw.ik(optimized, q)
    one, batch = pw.fk(optimized, legs, q), pw.fk(optimized, np.stack([legs, legs]), q)
    assert type(one.ambiguous) is np.bool_ and not one.ambiguous
    assert batch.ambiguous.shape == (2,) and not batch.ambiguous.any()


def test_tracking_bad_start_and_options(optimized):
    legs = pw.ik(optimized, np.zeros((5, 3)))
    for q0 in ([1e7, 0.0, 0.0], [1e308, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.0, 0.0]):
        with pytest.raises(ValueError, match="q0"):
            pw.fk_track(optimized, legs, q0)
    with pytest.raises(ValueError, match="q_prev"):
        pw.fk_track(optimized, legs, np.zeros(3), q_prev=[0.0, 1e7, 0.0])
    with pytest.raises(TypeError, match="options"):
        pw.fk_track(optimized, legs, np.zeros(3), options=None)
    with pytest.raises(TypeError, match="design"):
        pw.fk_track(None, legs, np.zeros(3))
    with pytest.raises(TypeError, match="options"):
        pw.fk(optimized, legs[0], np.zeros(3), options={"tol": 1e-9})
    with pytest.raises(TypeError, match="design"):
        pw.fk("paper-optimized", legs[0])


def test_local_fk_near_the_singular_line(optimized):
    # roll = yaw = 0 is singular for delta = 0 (paper §6): the damped steps must still converge.
    q = np.array([1e-4, 0.2, -2e-4])
    legs = pw.ik(optimized, q)
    r = pw.fk(optimized, legs, [0.0, 0.15, 0.0])
    assert r.converged
    np.testing.assert_allclose(pw.ik(optimized, r.q), legs, atol=1e-12)


def test_local_fk_fallback_to_nearest_mode(optimized):
    q = np.array([0.1, -0.2, 0.3])
    legs = pw.ik(optimized, q)
    opts = pw.NewtonOptions(max_iter=1)  # force the local solve to fail
    r = pw.fk(optimized, legs, q + 0.2, options=opts)
    assert r.converged.all() and r.fallback.all() and "fallback" in r.reason
    assert _same_rotation(r.q, q)
    r = pw.fk(optimized, legs, q + 0.2, options=pw.NewtonOptions(max_iter=1, fallback=False))
    assert not r.converged and "did not converge" in r.reason and np.all(np.isfinite(r.q))


def test_local_fk_no_assembly_raises(optimized):
    with pytest.raises(pw.NoAssemblyError, match="no real assembly"):
        pw.fk(optimized, [0.6, 0.6, 0.6], [0, 0, 0])
    with pytest.raises(pw.NoAssemblyError):
        pw.fk(optimized, [[0.25, 0.25, 0.25], [0.01, 0.01, 0.01]])


@pytest.mark.parametrize("bad", [[0.2, 0.2], [0.2, np.nan, 0.2], [0.2, -0.2, 0.2], [0.2, 0.0, 0.2]])
def test_local_fk_bad_legs(optimized, bad):
    with pytest.raises(ValueError, match="legs"):
        pw.fk(optimized, bad, [0, 0, 0])


def test_local_fk_bad_guess_and_options(optimized):
    with pytest.raises(ValueError, match="guess"):
        pw.fk(optimized, [0.25] * 3, [0, np.inf, 0])
    with pytest.raises(ValueError, match="tol"):
        pw.NewtonOptions(tol=-1.0)
    with pytest.raises(ValueError, match="max_iter"):
        pw.NewtonOptions(max_iter=0)


def test_local_fk_agrees_with_fsolve(optimized, rng):
    # Independent reference: SciPy's MINPACK hybrid solver on the Euler angles.
    for q in _poses(rng, 10):
        legs = pw.ik(optimized, q)
        guess = q + 0.01
        ref = fsolve(lambda x, legs=legs: pw.ik(optimized, x) - legs, guess, xtol=1e-12)
        r = pw.fk(optimized, legs, guess)
        np.testing.assert_allclose(r.q, ref, atol=1e-9)


# ---------------------------------------------------------------- all modes
def test_fig2_example_has_exactly_two_modes():
    d = pw.Design.preset("paper-fk-example")
    modes = pw.fk_all(d, pw.FIG2_LEGS)
    assert modes.shape == (2, 3)
    np.testing.assert_allclose(pw.ik(d, modes), np.broadcast_to(pw.FIG2_LEGS, (2, 3)), atol=1e-13)
    assert not _same_rotation(modes[0], modes[1], tol=1e-3)


def test_mode_polynomial_is_degree_8_with_the_modes_on_the_unit_circle():
    d = pw.Design.preset("paper-fk-example")
    c = pw.kinematics.mode_polynomial(d, pw.FIG2_LEGS)[0]
    assert c.shape == (9,) and abs(c[0]) > 1e-6 * np.abs(c).max()
    roots = np.roots(c)
    on = np.abs(np.abs(roots) - 1.0) < 1e-8
    assert on.sum() == 2  # the two real modes; the other six are complex
    # self-inversive: roots come in pairs z, 1/conj(z)
    for z in roots[~on]:
        assert np.min(np.abs(roots - 1.0 / np.conj(z))) < 1e-6


def test_all_modes_contains_the_true_pose_and_only_true_modes(preset, rng):
    q = _poses(rng, 300, span=0.5)
    legs = pw.ik(preset, q)
    m = pw.fk_all_batch(preset, legs)
    assert np.all(m.count >= 1) and np.all(m.count % 2 == 0) and m.count.max() <= 8
    assert np.all(m.residual[m.valid] <= 1e-12)
    assert np.all(m.q[~m.valid] == 0.0)
    for k in range(len(q)):
        modes = m.modes(k)
        np.testing.assert_allclose(pw.ik(preset, modes), np.broadcast_to(legs[k], modes.shape), atol=1e-12)
        assert np.min(rotation_angle(pw.rotation(q[k]), pw.rotation(modes))) < 1e-9


def _newton_multistart(design, legs, rng, n):
    guesses = np.column_stack(
        [rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi / 2, np.pi / 2, n), rng.uniform(-np.pi, np.pi, n)]
    )
    r = pw.fk(design, np.broadcast_to(legs, (n, 3)), guesses,
              options=pw.NewtonOptions(max_iter=100, fallback=False))
    found = []
    for qk in r.q[r.converged]:
        if all(not _same_rotation(qk, f, 1e-6) for f in found):
            found.append(qk)
    return np.array(found)


def test_all_modes_equal_the_set_found_by_random_start_newton(rng):
    # Leg sets with 2, 4, 6 and 8 modes: every Newton solution is a mode, every mode is found.
    d = pw.Design.preset("paper-initial")
    legs = rng.uniform(0.1, 0.5, (6000, 3))
    m = pw.fk_all_batch(d, legs)
    picks = [int(np.flatnonzero(m.count == c)[0]) for c in (2, 4, 6, 8)]
    for k in picks:
        newton = _newton_multistart(d, legs[k], rng, 3000)
        modes = m.modes(k)
        assert len(newton) == len(modes), (k, np.degrees(newton), np.degrees(modes))
        for qn in newton:
            assert np.min(rotation_angle(pw.rotation(qn), pw.rotation(modes))) < 1e-8


def test_all_modes_no_assembly(optimized):
    with pytest.raises(pw.NoAssemblyError, match="no real assembly"):
        pw.fk_all(optimized, [0.6, 0.6, 0.6])
    m = pw.fk_all_batch(optimized, [[0.6, 0.6, 0.6], [0.01, 0.3, 0.3]])
    assert list(m.count) == [0, 0] and np.all(np.isfinite(m.q))
    with pytest.raises(ValueError, match="legs"):
        pw.fk_all(optimized, [[0.25] * 3, [0.25] * 3])


def test_all_modes_with_twist(rng):
    d = pw.Design.preset("paper-optimized").replace(delta=0.35)
    q = _poses(rng, 50)
    m = pw.fk_all_batch(d, pw.ik(d, q))
    for k in range(len(q)):
        assert np.min(rotation_angle(pw.rotation(q[k]), pw.rotation(m.modes(k)))) < 1e-9


# ---------------------------------------------------------------- geometric (paper §4.1)
@pytest.mark.parametrize("step_deg", [1.0, 0.1])
def test_geometric_finds_both_fig2_modes(step_deg):
    d = pw.Design.preset("paper-fk-example")
    r = fk_geometric(d, pw.FIG2_LEGS, step=np.radians(step_deg))
    ref = pw.fk_all(d, pw.FIG2_LEGS)
    assert r.q.shape == (2, 3)
    np.testing.assert_allclose(r.q, ref, atol=1e-9)


def test_geometric_agrees_with_all_modes(rng):
    d = pw.Design.preset("paper-initial")
    legs = rng.uniform(0.12, 0.45, (3000, 3))
    m = pw.fk_all_batch(d, legs)
    ks = [int(np.flatnonzero(m.count == c)[0]) for c in (2, 4, 6)] + list(np.flatnonzero(m.count == 2)[:5])
    for k in ks:
        r = fk_geometric(d, legs[k], step=np.radians(0.5))
        assert len(r.q) == m.count[k]
        np.testing.assert_allclose(r.q, m.modes(k)[np.argsort(m.modes(k)[:, 2])], atol=1e-9)


def test_geometric_bad_input_and_empty():
    d = pw.Design.preset("paper-fk-example")
    r = fk_geometric(d, [0.6, 0.6, 0.6])
    assert r.q.shape == (0, 3) and "cannot reach" in r.reason
    with pytest.raises(ValueError, match="step"):
        fk_geometric(d, pw.FIG2_LEGS, step=0.0)
    with pytest.raises(ValueError, match="legs"):
        fk_geometric(d, [0.29, np.nan, 0.22])
