"""Leg vectors, lengths and the Jacobian rows of Eq. 5 (internal).

Design arrays: ``a`` (3, 3) base joints A_i, ``b`` (3, 3) platform joints B_i in the platform
frame, ``p`` (3,) the rotation centre P, all in metres (:attr:`parawrist.Design.a` etc.).
"""

from __future__ import annotations

import math

from .jit import njit_inline


@njit_inline
def leg_jacobian(R, a, b, p, J, d):
    """Leg lengths ``d`` (3,) and the Jacobian of Eq. 5 at rotation ``R``: row i = ``(R b_i) x s_i``.

    The one per-leg loop every compiled kernel shares (IK-based Newton, conditioning
    maps, the controllers' Euler-rate Jacobian).
    """
    for i in range(3):
        bx = R[0, 0] * b[i, 0] + R[0, 1] * b[i, 1] + R[0, 2] * b[i, 2]
        by = R[1, 0] * b[i, 0] + R[1, 1] * b[i, 1] + R[1, 2] * b[i, 2]
        bz = R[2, 0] * b[i, 0] + R[2, 1] * b[i, 1] + R[2, 2] * b[i, 2]
        lx = p[0] + bx - a[i, 0]
        ly = p[1] + by - a[i, 1]
        lz = p[2] + bz - a[i, 2]
        di = math.sqrt(lx * lx + ly * ly + lz * lz)
        d[i] = di
        sx, sy, sz = lx / di, ly / di, lz / di
        J[i, 0] = by * sz - bz * sy
        J[i, 1] = bz * sx - bx * sz
        J[i, 2] = bx * sy - by * sx


@njit_inline
def leg_lengths(roll, pitch, yaw, a, b, p, out):
    """Leg lengths of Eq. 2 at Euler angles ``(roll, pitch, yaw)`` into ``out`` (3,), m.

    Only the first two columns of R are formed: the platform joints lie in the plane w = 0
    (``b[:, 2] == 0`` for every design), so the third column never multiplies anything.
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r00, r10, r20 = cy * cp, sy * cp, -sp
    r01, r11, r21 = cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr
    for i in range(3):
        bx = b[i, 0]
        by = b[i, 1]
        lx = p[0] + r00 * bx + r01 * by - a[i, 0]
        ly = p[1] + r10 * bx + r11 * by - a[i, 1]
        lz = p[2] + r20 * bx + r21 * by - a[i, 2]
        out[i] = math.sqrt(lx * lx + ly * ly + lz * lz)
