import numpy as np
import pytest

import parawrist as pw
from parawrist.rotations import rotation_angle, skew, so3_exp


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_zyx_order(rng):
    for q in rng.uniform(-3, 3, (20, 3)):
        np.testing.assert_allclose(pw.rotation(q), _rz(q[2]) @ _ry(q[1]) @ _rx(q[0]), atol=1e-15)


def test_matches_scipy(rng):
    from scipy.spatial.transform import Rotation

    q = rng.uniform(-3, 3, (50, 3))
    ref = Rotation.from_euler("ZYX", q[:, ::-1]).as_matrix()
    np.testing.assert_allclose(pw.rotation(q), ref, atol=1e-14)


def test_batch_equals_single(rng):
    q = rng.uniform(-2, 2, (4, 5, 3))
    R = pw.rotation(q)
    assert R.shape == (4, 5, 3, 3)
    np.testing.assert_array_equal(R[2, 3], pw.rotation(q[2, 3]))


def test_euler_round_trip(rng):
    q = np.column_stack([rng.uniform(-3, 3, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3, 3, 200)])
    np.testing.assert_allclose(pw.euler_from_matrix(pw.rotation(q)), q, atol=1e-12)


def test_euler_gimbal_lock():
    q = np.array([0.3, np.pi / 2, 0.5])
    q2 = pw.euler_from_matrix(pw.rotation(q))
    assert np.all(np.isfinite(q2)) and q2[0] == 0.0
    np.testing.assert_allclose(pw.rotation(q2), pw.rotation(q), atol=1e-12)


def test_euler_unwrap_near():
    q = np.array([3.1, 0.2, -3.1])
    q2 = pw.euler_from_matrix(pw.rotation(q + [0.1, 0, -0.1]), near=q)
    np.testing.assert_allclose(q2, q + [0.1, 0, -0.1], atol=1e-12)  # not wrapped to -pi..pi


def test_euler_rate_matrix_is_angular_velocity(rng):
    # R_dot R^T = skew(w) with w = E(q) q_dot, by central differences.
    for _ in range(10):
        q, qd = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        eps = 1e-6
        Rd = (pw.rotation(q + eps * qd) - pw.rotation(q - eps * qd)) / (2 * eps)
        W = Rd @ pw.rotation(q).T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(pw.euler_rate_matrix(q) @ qd, w, atol=1e-9)
        Ed = (pw.euler_rate_matrix(q + eps * qd) - pw.euler_rate_matrix(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(pw.euler_rate_matrix_dot(q, qd), Ed, atol=1e-9)


def test_euler_rate_det_is_cos_pitch(rng):
    q = rng.uniform(-1.5, 1.5, (30, 3))
    np.testing.assert_allclose(np.linalg.det(pw.euler_rate_matrix(q)), np.cos(q[:, 1]), atol=1e-14)


def test_exp_and_angle(rng):
    v = rng.normal(size=(10, 3))
    R = so3_exp(v)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(rotation_angle(np.eye(3), R), np.linalg.norm(v, axis=1) % (2 * np.pi), atol=1e-12)
    np.testing.assert_allclose(skew(v[0]) @ v[1], np.cross(v[0], v[1]))
    assert rotation_angle(np.eye(3), so3_exp([1e-9, 0, 0])) == pytest.approx(1e-9, rel=1e-6)


@pytest.mark.parametrize("bad", [[0.0, 0.0], [np.nan, 0, 0], [[0, 0, np.inf]], "abc"])
def test_bad_angles(bad):
    with pytest.raises(ValueError, match="q"):
        pw.rotation(bad)


def test_numpy_reference_agrees_with_the_compiled_rotation():
    # rotations.rotation_array is the complex-capable NumPy copy the dynamics differentiate through
    from parawrist.rotations import euler_rate_array, rotation_array

    q = np.random.default_rng(7).uniform(-3.0, 3.0, (500, 3))
    np.testing.assert_allclose(rotation_array(q), pw.rotation(q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(euler_rate_array(q), pw.euler_rate_matrix(q), rtol=0, atol=1e-15)
    h = 1e-30  # complex step: Im R(q + ih e_k) / h = dR/dq_k, against central differences
    dR = rotation_array(q[:5] + 1j * h * np.array([0.0, 1.0, 0.0])).imag / h
    fd = (pw.rotation(q[:5] + [0, 1e-6, 0]) - pw.rotation(q[:5] - [0, 1e-6, 0])) / 2e-6
    np.testing.assert_allclose(dR, fd, atol=1e-9)


@pytest.mark.parametrize("R", [np.zeros((3, 3)), 5 * np.eye(3), np.diag([1.0, 1.0, -1.0]),
                               pw.rotation([0.1, 0.2, 0.3]) + 1e-3j, [[1, 0, 0], [0, 1]]])
def test_euler_from_matrix_refuses_non_rotations(R):
    with pytest.raises(ValueError, match="^R:"):
        pw.euler_from_matrix(R)


def test_pointing_error_of_a_far_line_of_sight_does_not_overflow():
    with np.errstate(over="raise", invalid="raise"):
        assert float(pw.pointing_error([0.0, 0.0, 0.0], [1e200, 1e200, 0.0])) == pytest.approx(np.pi / 4, abs=1e-15)
        assert float(pw.pointing_error([0.0, 0.0, 0.0], [1e-200, 0.0, 1e-200])) == pytest.approx(np.pi / 4, abs=1e-15)
