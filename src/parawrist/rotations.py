"""Rotations: ZYX Euler angles, matrices and angular-velocity maps, batched.

Convention (``docs/conventions.md``): an angle array is ``[roll, pitch, yaw]``
(the paper's omega, phi, psi) in radians and

    R = Rz(yaw) @ Ry(pitch) @ Rx(roll)

maps platform-frame vectors to the base frame (active, intrinsic Z-Y'-X'').
Angular velocities are base-frame vectors.  Every function broadcasts over any
leading shape ``...``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._core.so3 import euler_rate_batch, rotation_batch
from ._validate import as_angles, as_matrices, as_vectors
from .tolerances import GIMBAL_LOCK, ROTATION_ORTHO_TOL

__all__ = [
    "rotation",
    "euler_from_matrix",
    "euler_rate_matrix",
    "euler_rate_matrix_dot",
    "skew",
    "so3_exp",
    "rotation_angle",
    "rotation_unchecked",
    "euler_rate_matrix_unchecked",
    "euler_from_matrix_unchecked",
    "rotation_array",
    "euler_rate_array",
]


def rotation(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix of ZYX Euler angles.

    Parameters
    ----------
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]`` in rad, ``|angle| <= MAX_POSE_ANGLE`` (1e6).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
    """
    q = as_angles(q, "q")
    return rotation_unchecked(q)


def rotation_unchecked(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`rotation` of angles the caller has already validated (float64, shape (..., 3)).

    Evaluated by the compiled core (:func:`parawrist._core.so3.euler_to_matrix`, the one
    float64 definition of the rotation).
    """
    flat = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 3)
    out = np.empty((flat.shape[0], 3, 3))
    rotation_batch(flat, out)
    return out.reshape(q.shape[:-1] + (3, 3))


def rotation_array(q: NDArray[Any]) -> NDArray[Any]:
    """The same rotation in plain NumPy, for any dtype (complex for complex-step derivatives).

    The NumPy reference of :func:`parawrist._core.so3.euler_to_matrix`: the dynamics
    differentiate through it with complex angles, which the float64 kernels cannot take.
    """
    cr, cp, cy = np.cos(q[..., 0]), np.cos(q[..., 1]), np.cos(q[..., 2])
    sr, sp, sy = np.sin(q[..., 0]), np.sin(q[..., 1]), np.sin(q[..., 2])
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1),
    ], -2)


def euler_from_matrix(R: ArrayLike, near: ArrayLike | None = None) -> NDArray[np.float64]:
    """ZYX Euler angles of rotation matrices.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Proper rotation matrices.
    near : array_like, shape (..., 3), optional
        If given, roll and yaw are shifted by multiples of 2 pi to lie closest
        to ``near`` (continuity when tracking).

    Returns
    -------
    q : ndarray, shape (..., 3)
        ``[roll, pitch, yaw]`` rad, pitch in ``[-pi/2, pi/2]``, roll and yaw in
        ``(-pi, pi]`` (or near ``near``).  At pitch = +-pi/2 (gimbal lock) roll
        is set to 0 and the whole rotation about z is put into yaw.

    Raises
    ------
    ValueError
        If ``R`` is not real, finite, of shape (..., 3, 3), or not a proper rotation:
        ``max |R^T R - I|`` above ``tolerances.ROTATION_ORTHO_TOL`` or ``det R < 0``.
    """
    R = as_matrices(R, "R", 3, 3)
    if R.size:
        big = np.max(np.abs(R))
        if not big <= 1.0 + ROTATION_ORTHO_TOL:  # checked first: R^T R of huge entries overflows
            raise ValueError(f"R: not a rotation matrix, an entry of magnitude {big:.3g} > 1")
        ortho = np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)))
        if not ortho <= ROTATION_ORTHO_TOL:
            raise ValueError(f"R: not a rotation matrix, max |R^T R - I| = {ortho:.3g} > {ROTATION_ORTHO_TOL:g}")
        if np.any(np.linalg.det(R) < 0.0):
            raise ValueError("R: not a proper rotation (det R = -1: a reflection)")
    if near is not None:
        near = as_angles(near, "near")
    return euler_from_matrix_unchecked(R, near)


def euler_from_matrix_unchecked(R: NDArray[np.float64], near: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """:func:`euler_from_matrix` of matrices the caller knows are rotations (float64, (..., 3, 3))."""
    s = np.clip(-R[..., 2, 0], -1.0, 1.0)
    pitch = np.arcsin(s)
    cp = np.hypot(R[..., 2, 1], R[..., 2, 2])
    lock = cp < GIMBAL_LOCK  # roll and yaw are not separable
    roll = np.where(lock, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    # Use the better-conditioned atan2 form of the pitch away from the lock.
    pitch = np.where(lock, pitch, np.arctan2(-R[..., 2, 0], cp))
    q = np.stack([roll, pitch, yaw], axis=-1)
    if near is not None:
        try:
            near = np.broadcast_to(near, q.shape)
        except ValueError:
            raise ValueError(f"near: shape {np.shape(near)} does not match the rotations' shape {q.shape}") from None
        two_pi = 2.0 * np.pi
        q[..., 0] += two_pi * np.round((near[..., 0] - q[..., 0]) / two_pi)
        q[..., 2] += two_pi * np.round((near[..., 2] - q[..., 2]) / two_pi)
    return q


def euler_rate_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """The map ``E(q)`` from Euler-angle rates to base-frame angular velocity, ``w = E(q) q_dot``.

    Parameters
    ----------
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]`` rad.

    Returns
    -------
    E : ndarray, shape (..., 3, 3)
        Columns ``Rz Ry x``, ``Rz y``, ``z`` (the axes of roll, pitch and yaw in
        the base frame).  ``det E = cos(pitch)``: singular at pitch = +-pi/2.
    """
    q = as_angles(q, "q")
    return euler_rate_matrix_unchecked(q)


def euler_rate_matrix_unchecked(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`euler_rate_matrix` of angles the caller has already validated (float64, shape (..., 3)).

    Evaluated by the compiled core (:func:`parawrist._core.so3.euler_rate`).
    """
    flat = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 3)
    out = np.empty((flat.shape[0], 3, 3))
    euler_rate_batch(flat, out)
    return out.reshape(q.shape[:-1] + (3, 3))


def euler_rate_array(q: NDArray[Any]) -> NDArray[Any]:
    """:func:`euler_rate_matrix` in plain NumPy for any dtype (the complex-step reference)."""
    cp, cy = np.cos(q[..., 1]), np.cos(q[..., 2])
    sp, sy = np.sin(q[..., 1]), np.sin(q[..., 2])
    z, o = np.zeros_like(cp), np.ones_like(cp)
    return np.stack([
        np.stack([cy * cp, -sy, z], -1),
        np.stack([sy * cp, cy, z], -1),
        np.stack([-sp, z, o], -1),
    ], -2)


def euler_rate_matrix_dot(q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of :func:`euler_rate_matrix`, so ``w_dot = E q_ddot + E_dot q_dot``.

    Parameters
    ----------
    q, qd : array_like, shape (..., 3)
        Euler angles (rad) and their rates (rad/s).

    Returns
    -------
    E_dot : ndarray, shape (..., 3, 3), 1/s
    """
    q = as_angles(q, "q")
    qd = as_vectors(qd, "qd")
    q, qd = np.broadcast_arrays(q, qd)
    cp, cy = np.cos(q[..., 1]), np.cos(q[..., 2])
    sp, sy = np.sin(q[..., 1]), np.sin(q[..., 2])
    pd, yd = qd[..., 1], qd[..., 2]
    Ed = np.zeros(q.shape[:-1] + (3, 3))
    Ed[..., 0, 0] = -sy * yd * cp - cy * sp * pd
    Ed[..., 1, 0] = cy * yd * cp - sy * sp * pd
    Ed[..., 2, 0] = -cp * pd
    Ed[..., 0, 1] = -cy * yd
    Ed[..., 1, 1] = -sy * yd
    return Ed


def skew(v: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric cross-product matrix, ``skew(v) @ a == cross(v, a)``; ``(..., 3) -> (..., 3, 3)``."""
    v = np.asarray(v, dtype=np.float64)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1] = -v[..., 2]
    S[..., 0, 2] = v[..., 1]
    S[..., 1, 0] = v[..., 2]
    S[..., 1, 2] = -v[..., 0]
    S[..., 2, 0] = -v[..., 1]
    S[..., 2, 1] = v[..., 0]
    return S


def so3_exp(phi: ArrayLike) -> NDArray[np.float64]:
    """Rotation by the rotation vector ``phi`` (axis times angle, rad), Rodrigues' formula; ``(..., 3) -> (..., 3, 3)``."""
    phi = np.asarray(phi, dtype=np.float64)
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = skew(phi)
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    return np.eye(3) + a * K + b * (K @ K)


def rotation_angle(R1: ArrayLike, R2: ArrayLike) -> NDArray[np.float64]:
    """Angle of the relative rotation ``R1^T R2``, rad, ``(..., 3, 3) x (..., 3, 3) -> (...)``."""
    R1 = np.asarray(R1, dtype=np.float64)
    R2 = np.asarray(R2, dtype=np.float64)
    tr = np.einsum("...ji,...ji->...", R1, R2)
    c = np.clip((tr - 1.0) / 2.0, -1.0, 1.0)
    # acos loses precision near 0: use the skew part for small angles.
    Rr = np.swapaxes(R1, -1, -2) @ R2
    s = 0.5 * np.linalg.norm(
        np.stack([Rr[..., 2, 1] - Rr[..., 1, 2], Rr[..., 0, 2] - Rr[..., 2, 0], Rr[..., 1, 0] - Rr[..., 0, 1]], -1),
        axis=-1,
    )
    return np.arctan2(s, c)
