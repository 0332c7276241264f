"""Singularities (paper §6) and the velocity maps they come from.

Ladder: analytic cases (the paper's line, the closed-form home determinant), an
exact identity (the twist moves the singular set rigidly), independent
references (finite differences of the IK, scipy's expm and brentq), seeded random
poses, near-singular poses, determinism.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

import parawrist as pw
from parawrist.kinematics.singularity import (
    NEAR_ZERO,
    SingularSet,
    find_singularities,
    home_measure,
    project_to_singular,
    singular_curve,
    singular_line,
    singular_line_check,
    singularity_measure,
)
from parawrist.rotations import rotation_angle, skew

PRESETS = ["paper-optimized", "paper-initial", "paper-fk-example"]
PITCHES = np.linspace(-1.2, 1.2, 25)


def rel_det(design, q):
    """``det J / rp^3`` through the public API (independent of singularity_measure)."""
    return pw.jacobian_det(design, q) / design.rp**3


# ---------------------------------------------------------------------------- delta = 0: the paper's line
@pytest.mark.parametrize("name", PRESETS)
def test_paper_line_is_singular_for_every_pitch(name):
    d = pw.Design.preset(name)
    q = np.stack([np.zeros_like(PITCHES), PITCHES, np.zeros_like(PITCHES)], axis=-1)
    assert np.all(np.abs(rel_det(d, q)) < 1e-12)
    assert np.all(pw.inverse_condition(d, q) < 1e-12)
    chk = singular_line_check(d, PITCHES)
    assert chk.max_deviation < 1e-12
    assert chk.all_singular  # zero on the line, sign change across roll = 0 and across yaw = 0


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("q", [(0.1, 0.0, 0.0), (0.0, 0.2, 0.1), (0.0, 0.0, 0.1), (0.2, 0.3, -0.2)])
def test_off_line_poses_are_regular(name, q):
    d = pw.Design.preset(name)
    # (0.1, 0, 0) is the weakest: det J(roll, 0, 0) is cubic in roll, ~ -6e-5 to -2e-4 here;
    # still seven decades above the zero threshold.
    assert abs(singularity_measure(d, q)) > 1e-5
    assert singularity_measure(d, q, kind="inverse_condition") > 1e-5


def test_det_is_cubic_in_roll_at_zero_pitch(optimized):
    # det J(roll, 0, 0) ~ c roll^3: a 10x smaller roll gives a 1000x smaller det.
    r = np.array([1e-1, 1e-2, 1e-3])
    D = singularity_measure(optimized, np.stack([r, 0 * r, 0 * r], axis=-1))
    np.testing.assert_allclose(D[1:] / D[:-1], 1e-3, rtol=2e-2)


def test_measure_is_normalised_and_batched(optimized, rng):
    q = rng.uniform(-0.8, 0.8, (4, 5, 3))
    D = singularity_measure(optimized, q)
    assert D.shape == (4, 5)
    assert np.all(np.abs(D) <= 1.0)  # Hadamard: |det J| <= rp^3
    np.testing.assert_allclose(D, rel_det(optimized, q), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(singularity_measure(optimized, q[1, 2]), D[1, 2])
    ic = singularity_measure(optimized, q, kind="inverse_condition")
    np.testing.assert_array_equal(ic, pw.inverse_condition(optimized, q))


@pytest.mark.parametrize("name", PRESETS)
def test_finder_on_roll_zero_plane_recovers_exactly_the_line(name):
    d = pw.Design.preset(name)
    res = find_singularities(d, roll_range=(0.0, 0.0), pitch_range=(-0.8, 0.8), yaw_range=(-0.8, 0.8), step=0.05)
    assert len(res) >= res.axes[1].size  # at least one point per grid pitch
    assert np.all(np.abs(res.q[:, 0]) < 1e-6)
    assert np.all(np.abs(res.q[:, 2]) < 1e-6)
    np.testing.assert_allclose(np.unique(np.round(res.q[:, 1], 9)), np.round(res.axes[1], 9))
    assert np.all(np.abs(res.det) < NEAR_ZERO)


@pytest.mark.parametrize("name", PRESETS)
def test_finder_in_a_box_contains_the_line_and_more(name):
    """In 3-D the singular set is a surface through the paper's line, not the line alone."""
    d = pw.Design.preset(name)
    res = find_singularities(d, step=0.1)
    assert isinstance(res, SingularSet)
    assert np.all(np.abs(res.det) < 1e-12)
    assert np.all(res.inverse_condition < 1e-10)
    # Every grid node of the line is among the points ...
    on_line = (np.abs(res.q[:, 0]) < 1e-6) & (np.abs(res.q[:, 2]) < 1e-6)
    np.testing.assert_allclose(np.sort(res.q[on_line, 1]), res.axes[1], atol=1e-12)
    # ... every point with roll ~ 0 is on the line (roll = 0 is the line's plane) ...
    roll0 = np.abs(res.q[:, 0]) < 1e-6
    assert np.all(np.abs(res.q[roll0, 2]) < 1e-6)
    # ... but the surface reaches far off the line.
    assert np.max(np.abs(res.q[:, 0])) > 0.7


def test_off_line_singular_point_checked_by_finite_differences(optimized):
    # A point of the surface yaw = g(roll, pitch): an independent 1-D root in yaw ...
    g = brentq(lambda y: rel_det(optimized, [0.3, 0.3, y]), -0.2, 0.2, xtol=1e-15)
    assert g == pytest.approx(0.04230282278168748, abs=1e-12)
    # ... where the numerical Jacobian of the IK (no use of jacobian()) is rank deficient too.
    q = np.array([0.3, 0.3, g])
    eps = 1e-6
    cols = [(pw.ik(optimized, q + eps * e) - pw.ik(optimized, q - eps * e)) / (2 * eps) for e in np.eye(3)]
    sv = np.linalg.svd(np.stack(cols, axis=-1), compute_uv=False)
    assert sv[-1] / sv[0] < 1e-8
    # A regular point for contrast.
    cols = [(pw.ik(optimized, [0.3, 0.3, 0] + eps * e) - pw.ik(optimized, [0.3, 0.3, 0] - eps * e)) / (2 * eps)
            for e in np.eye(3)]
    sv = np.linalg.svd(np.stack(cols, axis=-1), compute_uv=False)
    assert sv[-1] / sv[0] > 1e-2


def test_finder_points_match_independent_brentq(optimized):
    res = find_singularities(optimized, roll_range=(0.1, 0.6), pitch_range=(-0.5, 0.5), yaw_range=(-0.8, 0.8),
                             step=0.1)
    # Points found on yaw edges: compare with a scalar root in yaw at the same roll, pitch.
    grid_rp = np.isin(np.round(res.q[:, 0], 12), np.round(res.axes[0], 12)) & np.isin(
        np.round(res.q[:, 1], 12), np.round(res.axes[1], 12))
    pts = res.q[grid_rp]
    assert pts.shape[0] >= 20
    for r, p, y in pts[::5]:
        ref = brentq(lambda yy, r=r, p=p: rel_det(optimized, [r, p, yy]), y - 0.05, y + 0.05, xtol=1e-15)
        assert y == pytest.approx(ref, abs=1e-10)


# ---------------------------------------------------------------------------- delta != 0
@pytest.fixture
def twisted(optimized):
    return optimized.replace(delta=0.3)


def test_home_is_regular_with_a_twist(twisted):
    assert abs(singularity_measure(twisted, [0, 0, 0])) > 0.3
    assert pw.inverse_condition(twisted, [0, 0, 0]) > 0.15
    chk = singular_line_check(twisted, PITCHES)
    assert not chk.all_singular
    assert np.all(np.abs(chk.det_on_line) > 1e-3)


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("delta", [-1.0, -0.3, 0.0, 0.05, 0.3, 0.5, 2.0])
def test_home_measure_closed_form(name, delta):
    # Long cylinders and stroke so that every twist keeps the home legs inside the stroke.
    d = pw.Design.preset(name, delta=delta, cylinder_length=0.25, stroke=(0.17, 0.41))
    assert home_measure(d) == pytest.approx(singularity_measure(d, [0, 0, 0]), abs=1e-14)


def test_twist_moves_the_singular_set_rigidly(optimized, rng):
    """J_delta(R) = J_0(R Rz(delta)): the same leg geometry, reached by another rotation."""
    for delta in (0.3, -0.5, 1.0):
        dt = optimized.replace(delta=delta)
        q = rng.uniform(-0.8, 0.8, (50, 3))
        q0 = pw.euler_from_matrix(pw.rotation(q) @ pw.rotation([0, 0, delta]))
        np.testing.assert_allclose(pw.jacobian(dt, q), pw.jacobian(optimized, q0), atol=1e-15)
        line = singular_line(dt, PITCHES)
        assert np.all(np.abs(singularity_measure(dt, line)) < 1e-12)
        np.testing.assert_allclose(line[PITCHES.size // 2], [0.0, 0.0, -delta], atol=1e-15)


def test_finder_with_a_twist(twisted):
    res = find_singularities(twisted, step=0.1)
    assert len(res) > 100
    assert np.all(np.abs(res.det) < 1e-12)
    assert np.all(res.inverse_condition < 1e-10)
    # None near the paper's line; the nearest (over pitch in [-0.8, 0.8]) is 0.2408 rad away.
    dist = np.hypot(res.q[:, 0], res.q[:, 2])
    assert dist.min() > 0.2
    # Every point is also singular by the rigid-motion identity: R Rz(delta) is singular for delta = 0.
    q0 = pw.euler_from_matrix(pw.rotation(res.q) @ pw.rotation([0, 0, twisted.delta]))
    assert np.all(np.abs(singularity_measure(twisted.replace(delta=0.0), q0)) < 1e-12)


def test_singular_curve_without_twist_is_the_line(preset):
    c = singular_curve(preset, [-0.6, 0.0, 0.6])
    assert np.all(c.found)
    np.testing.assert_array_equal(c.distance, 0.0)
    np.testing.assert_array_equal(c.q[:, [0, 2]], 0.0)


def test_singular_curve_leaves_home_with_the_twist(optimized):
    pitch = np.array([-0.6, 0.0, 0.6])
    for delta in (0.05, 0.3):
        d = optimized.replace(delta=delta)
        c = singular_curve(d, pitch)
        assert np.all(c.found)
        assert np.all(np.abs(c.det) < 1e-12)
        # At pitch 0 the nearest singular pose is exactly yaw = -delta (the rotated home).
        np.testing.assert_allclose(c.q[1], [0.0, 0.0, -delta], atol=1e-9)
        assert c.distance[1] == pytest.approx(delta, abs=1e-9)
        # Nothing singular strictly inside the disc of that radius (det keeps the home sign).
        for k in range(pitch.size):
            th, rr = np.meshgrid(np.linspace(-np.pi, np.pi, 720, endpoint=False),
                                 np.linspace(0.0, 0.999 * c.distance[k], 100))
            q = np.stack([rr * np.cos(th), np.full_like(th, pitch[k]), rr * np.sin(th)], axis=-1)
            assert np.all(np.sign(singularity_measure(d, q)) == np.sign(home_measure(d)))
    # Reference values quoted in the module docstring (paper-optimized, delta = 0.3).
    c = singular_curve(optimized.replace(delta=0.3), [-0.6, 0.6])
    np.testing.assert_allclose(c.distance, [0.27303, 0.30041], atol=5e-5)
    np.testing.assert_allclose(c.q[:, [0, 2]], [[-0.08793, -0.25848], [0.08141, -0.28917]], atol=5e-5)
    # The opposite twist mirrors roll and yaw.
    m = singular_curve(optimized.replace(delta=-0.3), [-0.6, 0.6])
    np.testing.assert_allclose(m.q[:, [0, 2]], -c.q[:, [0, 2]], atol=1e-9)


def test_project_to_singular(twisted, rng):
    q0 = singular_line(twisted, rng.uniform(-0.8, 0.8, 20)) + rng.normal(0, 0.02, (20, 3))
    q, ok = project_to_singular(twisted, q0)
    assert ok.all()
    assert np.all(np.abs(singularity_measure(twisted, q)) <= NEAR_ZERO)
    assert np.all(np.linalg.norm(q - q0, axis=1) < 0.1)


def test_results_are_frozen_and_deterministic(optimized):
    a = find_singularities(optimized, step=0.2)
    b = find_singularities(optimized, step=0.2)
    np.testing.assert_array_equal(a.q, b.q)
    with pytest.raises(ValueError):
        a.q[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a.reason = "x"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"step": 0.0}, "step"),
        ({"step": float("nan")}, "step"),
        ({"roll_range": (0.5, -0.5)}, "roll_range"),
        ({"yaw_range": (0.0, float("inf"))}, "yaw_range"),
        ({"pitch_range": 0.3}, "pitch_range"),
        ({"step": 1e-4}, "step"),  # too many grid points
        ({"near_zero": -1.0}, "near_zero"),
    ],
)
def test_finder_rejects_bad_arguments(optimized, kwargs, field):
    with pytest.raises(ValueError, match=field):
        find_singularities(optimized, **kwargs)


def test_measures_reject_bad_input(optimized):
    with pytest.raises(ValueError, match="q"):
        singularity_measure(optimized, [np.nan, 0, 0])
    with pytest.raises(ValueError, match="q"):
        singularity_measure(optimized, [0, 0])
    with pytest.raises(ValueError, match="kind"):
        singularity_measure(optimized, [0, 0, 0], kind="cond")
    with pytest.raises(TypeError, match="design"):
        singularity_measure("paper-optimized", [0, 0, 0])
    with pytest.raises(ValueError, match="pitch"):
        singular_curve(optimized, [0.0, np.inf])
    with pytest.raises(ValueError, match="pitch"):
        singular_line_check(optimized, np.nan)


# ---------------------------------------------------------------------------- the velocity maps
def random_poses(rng, n=20):
    return rng.uniform(-0.8, 0.8, (n, 3))


@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.parametrize("delta", [0.0, 0.3])
def test_jacobian_against_rotation_finite_differences(name, delta, rng):
    """d_dot = J w: move the platform along R(t) = expm(t [w]x) R(q) and differentiate the IK."""
    d = pw.Design.preset(name, delta=delta)
    eps = 1e-5
    poses = np.concatenate([random_poses(rng), [[0.0, 0.3, 0.0], [1e-3, 0.3, 0.0]]])  # incl. (near-)singular
    for q in poses:
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        R = pw.rotation(q)
        qp = pw.euler_from_matrix(expm(eps * skew(w)) @ R, near=q)
        qm = pw.euler_from_matrix(expm(-eps * skew(w)) @ R, near=q)
        fd = (pw.ik(d, qp) - pw.ik(d, qm)) / (2 * eps)
        Jw = pw.jacobian(d, q) @ w
        assert np.linalg.norm(fd - Jw) <= 1e-8 * max(np.linalg.norm(Jw), d.rp)


@pytest.mark.parametrize("delta", [0.0, 0.3])
def test_jacobian_euler_against_angle_finite_differences(optimized, delta, rng):
    d = optimized.replace(delta=delta)
    eps = 1e-6
    for q in random_poses(rng):
        Jq = pw.jacobian_euler(d, q)
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            fd = (pw.ik(d, q + e) - pw.ik(d, q - e)) / (2 * eps)
            np.testing.assert_allclose(fd, Jq[:, k], rtol=0, atol=1e-9)
    # Batched form equals the single poses.
    q = random_poses(rng, 6).reshape(2, 3, 3)
    np.testing.assert_allclose(pw.jacobian_euler(d, q)[1, 2], pw.jacobian_euler(d, q[1, 2]), atol=0)


def test_euler_rate_matrix_against_rotation_derivative(rng):
    """R_dot R^T = skew(w) with w = E(q) q_dot (base-frame angular velocity)."""
    eps = 1e-6
    for _ in range(30):
        q = rng.uniform(-1.5, 1.5, 3)
        qd = rng.normal(size=3)
        Rd = (pw.rotation(q + eps * qd) - pw.rotation(q - eps * qd)) / (2 * eps)
        W = Rd @ pw.rotation(q).T
        np.testing.assert_allclose(W, -W.T, atol=1e-9)  # skew-symmetric
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(pw.euler_rate_matrix(q) @ qd, w, atol=1e-9)
    q = rng.uniform(-1, 1, (2, 4, 3))
    assert np.linalg.det(pw.euler_rate_matrix(q)) == pytest.approx(np.cos(q[..., 1]), abs=1e-14)


def test_euler_rate_matrix_dot_against_finite_differences(rng):
    eps = 1e-6
    for _ in range(30):
        q = rng.uniform(-1.5, 1.5, 3)
        qd = rng.normal(size=3)
        fd = (pw.euler_rate_matrix(q + eps * qd) - pw.euler_rate_matrix(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(pw.euler_rate_matrix_dot(q, qd), fd, atol=1e-8)
    # And w_dot = E q_ddot + E_dot q_dot along a curve q(t) = q0 + qd t + qdd t^2 / 2.
    q0, qd, qdd = rng.uniform(-1, 1, 3), rng.normal(size=3), rng.normal(size=3)

    def w(t):
        return pw.euler_rate_matrix(q0 + qd * t + 0.5 * qdd * t * t) @ (qd + qdd * t)

    wd = (w(eps) - w(-eps)) / (2 * eps)
    np.testing.assert_allclose(pw.euler_rate_matrix(q0) @ qdd + pw.euler_rate_matrix_dot(q0, qd) @ qd, wd,
                               atol=1e-8)


def test_rotation_angle_of_expm_step(rng):
    # Sanity of the perturbation used above: the step rotates by exactly eps.
    q = rng.uniform(-0.8, 0.8, 3)
    w = np.array([0.0, 0.6, 0.8])
    R = pw.rotation(q)
    assert rotation_angle(R, expm(1e-3 * skew(w)) @ R) == pytest.approx(1e-3, rel=1e-9)
