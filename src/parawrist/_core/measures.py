"""Jacobian measures on many poses: closed-form singular values of 3x3 matrices, det J grids (internal).

The singular values avoid one LAPACK SVD per node (a 1 deg map holds millions):

* ``lambda_1``, the largest eigenvalue of ``A = J^T J``, by the trigonometric formula for a
  symmetric 3x3 matrix (O. K. Smith, Comm. ACM 4(4), 1961); relative error ~ machine epsilon;
* ``lambda_2 lambda_3 = det(J)^2 / lambda_1`` and
  ``lambda_2 + lambda_3 = (||cof J||_F^2 - lambda_2 lambda_3) / lambda_1`` (the second invariant
  of ``A`` is the squared Frobenius norm of the cofactor matrix of ``J``), solved as a quadratic
  with the cancellation-free root ``lambda_3 = (lambda_2 lambda_3) / lambda_2``.  Because
  ``det J`` and the cofactors are computed from ``J`` itself, ``sigma_2`` and ``sigma_min`` keep
  their *relative* accuracy near a singularity (an eigenvalue solver of ``J^T J`` alone would
  floor ``sigma_min`` at ``sqrt(eps) sigma_max`` ~ 1e-8 sigma_max).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .layout import geometry
from .legs import leg_jacobian
from .so3 import euler_to_matrix


@njit
def sv3(J):
    """Singular values ``(s1 >= s2 >= s3)`` and ``det`` of one 3x3 matrix (module docstring)."""
    j00, j01, j02 = J[0, 0], J[0, 1], J[0, 2]
    j10, j11, j12 = J[1, 0], J[1, 1], J[1, 2]
    j20, j21, j22 = J[2, 0], J[2, 1], J[2, 2]
    # Cofactors of J: det J and ||cof J||_F^2 = l1 l2 + l1 l3 + l2 l3 (second invariant of J^T J),
    # both from the entries of J, so they keep their relative accuracy when J is nearly singular.
    c00 = j11 * j22 - j12 * j21
    c01 = j12 * j20 - j10 * j22
    c02 = j10 * j21 - j11 * j20
    c10 = j02 * j21 - j01 * j22
    c11 = j00 * j22 - j02 * j20
    c12 = j01 * j20 - j00 * j21
    c20 = j01 * j12 - j02 * j11
    c21 = j02 * j10 - j00 * j12
    c22 = j00 * j11 - j01 * j10
    det = j00 * c00 + j01 * c01 + j02 * c02
    inv2 = (c00 * c00 + c01 * c01 + c02 * c02 + c10 * c10 + c11 * c11 + c12 * c12
            + c20 * c20 + c21 * c21 + c22 * c22)
    # A = J^T J (symmetric)
    a00 = j00 * j00 + j10 * j10 + j20 * j20
    a11 = j01 * j01 + j11 * j11 + j21 * j21
    a22 = j02 * j02 + j12 * j12 + j22 * j22
    a01 = j00 * j01 + j10 * j11 + j20 * j21
    a02 = j00 * j02 + j10 * j12 + j20 * j22
    a12 = j01 * j02 + j11 * j12 + j21 * j22
    tr = a00 + a11 + a22
    if tr <= 0.0:
        return 0.0, 0.0, 0.0, det
    q = tr / 3.0
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 1e-30 * q * q:  # A = q I: all three equal
        lam1 = q
    else:
        p = math.sqrt(p2 / 6.0)
        detb = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
                + a02 * (a01 * a12 - b11 * a02))
        r = detb / (2.0 * p * p * p)
        r = min(max(r, -1.0), 1.0)
        lam1 = q + 2.0 * p * math.cos(math.acos(r) / 3.0)
    lam1 = max(lam1, q)                # the largest eigenvalue is at least the mean
    prod = det * det / lam1            # l2 l3
    s23 = max((inv2 - prod) / lam1, 0.0)  # l2 + l3 (from the invariant: no cancellation)
    disc = max(s23 * s23 - 4.0 * prod, 0.0)
    lam2 = 0.5 * (s23 + math.sqrt(disc))
    lam3 = prod / lam2 if lam2 > 0.0 else 0.0
    lam2 = min(lam2, lam1)
    lam3 = min(lam3, lam2)
    return math.sqrt(lam1), math.sqrt(lam2), math.sqrt(lam3), det


@njit
def sv3_batch(Js, out_sv, out_det):
    """:func:`sv3` of each matrix of ``Js`` (N, 3, 3) into ``out_sv`` (N, 3) and ``out_det`` (N,)."""
    for k in range(Js.shape[0]):
        s1, s2, s3, d = sv3(Js[k])
        out_sv[k, 0] = s1
        out_sv[k, 1] = s2
        out_sv[k, 2] = s3
        out_det[k] = d


@njit
def measures_points(q, geom, out_det, out_ic):
    """det J (Eq. 5) and sigma_min / sigma_max at poses ``q`` (n, 3)."""
    a, b, p = geometry(geom)
    J = np.empty((3, 3))
    R = np.empty((3, 3))
    d = np.empty(3)
    for k in range(q.shape[0]):
        euler_to_matrix(q[k, 0], q[k, 1], q[k, 2], R)
        leg_jacobian(R, a, b, p, J, d)
        s1, s2, s3, det = sv3(J)
        out_det[k] = det
        out_ic[k] = s3 / s1 if s1 > 0.0 else 0.0


@njit
def det_grid(roll, pitch, yaw, geom, out):
    """det J (Eq. 5) on the grid ``roll x pitch x yaw`` into ``out`` (nr, np, ny), m^3."""
    a, b, p = geometry(geom)
    J = np.empty((3, 3))
    R = np.empty((3, 3))
    d = np.empty(3)
    for i in range(roll.size):
        for j in range(pitch.size):
            for k in range(yaw.size):
                euler_to_matrix(roll[i], pitch[j], yaw[k], R)
                leg_jacobian(R, a, b, p, J, d)
                out[i, j, k] = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                                - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                                + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))
