"""SO(3) primitives: the ZYX rotation and its inverse, the Cayley retraction, Euler-rate maps (internal).

Conventions (docs/conventions.md): ``R = Rz(yaw) Ry(pitch) Rx(roll)``, angles ``[roll, pitch, yaw]``;
``w = E(q) q_dot`` with ``w`` the angular velocity in the base frame.
"""

from __future__ import annotations

import math

from ..tolerances import GIMBAL_LOCK
from .jit import njit, njit_inline


@njit_inline
def euler_to_matrix(roll, pitch, yaw, R):
    """Write ``Rz(yaw) Ry(pitch) Rx(roll)`` into ``R`` (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    R[0, 0] = cy * cp
    R[0, 1] = cy * sp * sr - sy * cr
    R[0, 2] = cy * sp * cr + sy * sr
    R[1, 0] = sy * cp
    R[1, 1] = sy * sp * sr + cy * cr
    R[1, 2] = sy * sp * cr - cy * sr
    R[2, 0] = -sp
    R[2, 1] = cp * sr
    R[2, 2] = cp * cr


@njit
def matrix_to_euler(R, near_roll, near_yaw, out):
    """ZYX Euler angles of ``R`` into ``out`` (3,), roll/yaw unwrapped towards ``near_*``."""
    cp = math.hypot(R[2, 1], R[2, 2])
    if cp < GIMBAL_LOCK:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    else:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    pitch = math.atan2(-R[2, 0], cp)
    two_pi = 2.0 * math.pi
    roll += two_pi * math.floor((near_roll - roll) / two_pi + 0.5)
    yaw += two_pi * math.floor((near_yaw - yaw) / two_pi + 0.5)
    out[0] = roll
    out[1] = pitch
    out[2] = yaw


@njit_inline
def det3(A):
    """Determinant of a 3x3 matrix (expanded along the first row)."""
    return (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
            + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))


@njit
def solve3(A, rhs, x):
    """Solve the 3x3 system ``A x = rhs`` by the adjugate; return ``det A``."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        return 0.0
    c10 = A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]
    c11 = A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
    c12 = A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]
    c20 = A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]
    c21 = A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]
    c22 = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    x[0] = (c00 * rhs[0] + c10 * rhs[1] + c20 * rhs[2]) / det
    x[1] = (c01 * rhs[0] + c11 * rhs[1] + c21 * rhs[2]) / det
    x[2] = (c02 * rhs[0] + c12 * rhs[1] + c22 * rhs[2]) / det
    return det


@njit
def cayley_left(v0, v1, v2, R, out):
    """``out = cay(v) @ R`` with the Cayley map of the rotation vector ``v`` (exact rotation).

    cay(v) = I + 2 / (1 + |v/2|^2) (K + K^2),  K = skew(v / 2); it agrees with exp(v)
    to second order, which keeps Newton's quadratic convergence without trig.
    """
    x, y, z = 0.5 * v0, 0.5 * v1, 0.5 * v2
    f = 2.0 / (1.0 + x * x + y * y + z * z)
    c00 = 1.0 + f * (-(y * y) - z * z)
    c11 = 1.0 + f * (-(x * x) - z * z)
    c22 = 1.0 + f * (-(x * x) - y * y)
    c01 = f * (-z + x * y)
    c10 = f * (z + x * y)
    c02 = f * (y + x * z)
    c20 = f * (-y + x * z)
    c12 = f * (-x + y * z)
    c21 = f * (x + y * z)
    for j in range(3):
        r0, r1, r2 = R[0, j], R[1, j], R[2, j]
        out[0, j] = c00 * r0 + c01 * r1 + c02 * r2
        out[1, j] = c10 * r0 + c11 * r1 + c12 * r2
        out[2, j] = c20 * r0 + c21 * r1 + c22 * r2


@njit
def euler_rate(q, E):
    """E(q) with w = E q_dot (columns Rz Ry x, Rz y, z)."""
    cp, sp = math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    E[0, 0] = cy * cp
    E[1, 0] = sy * cp
    E[2, 0] = -sp
    E[0, 1] = -sy
    E[1, 1] = cy
    E[2, 1] = 0.0
    E[0, 2] = 0.0
    E[1, 2] = 0.0
    E[2, 2] = 1.0


@njit
def euler_rate_dot_times(q, qd, out):
    """``E_dot(q, qd) @ qd`` into ``out`` (3,)."""
    cp, sp = math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    pd, yd = qd[1], qd[2]
    e00 = -sy * yd * cp - cy * sp * pd
    e10 = cy * yd * cp - sy * sp * pd
    e20 = -cp * pd
    e01 = -cy * yd
    e11 = -sy * yd
    out[0] = e00 * qd[0] + e01 * qd[1]
    out[1] = e10 * qd[0] + e11 * qd[1]
    out[2] = e20 * qd[0]


@njit
def solve_euler_rate(q, y, x):
    """Solve ``E(q) x = y`` (closed form; ``det E = cos(pitch)``)."""
    cp, sp = math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    x0 = (cy * y[0] + sy * y[1]) / cp
    x[1] = -sy * y[0] + cy * y[1]
    x[2] = y[2] + sp * x0
    x[0] = x0


@njit
def rotation_batch(q, out):
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` of every row of ``q`` (N, 3) rad into ``out`` (N, 3, 3)."""
    for k in range(q.shape[0]):
        euler_to_matrix(q[k, 0], q[k, 1], q[k, 2], out[k])


@njit
def euler_rate_batch(q, out):
    """``E(q)`` (``w = E q_dot``) of every row of ``q`` (N, 3) rad into ``out`` (N, 3, 3)."""
    for k in range(q.shape[0]):
        euler_rate(q[k], out[k])
