"""Velocity kinematics: the Jacobian of paper §6 (Eq. 4-5) and its conditioning.

Dexterity is the inverse condition number ``sigma_min / sigma_max`` of the Jacobian
(``d_dot = J w``), in ``[0, 1]`` (0 = singular, 1 = isotropic).  :func:`jacobian_measures` and
:func:`singular_values3` compute it from a compiled closed form (``parawrist._core.measures``)
for the millions of poses of a workspace map; :func:`inverse_condition` is the LAPACK reference.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._core import measures
from .._core import single as _single
from .._validate import angles3_or_none, as_angles, as_matrices, pow2_scale
from ..design import Design, as_design
from ..rotations import euler_rate_matrix_unchecked
from .inverse import leg_geometry

__all__ = ["jacobian", "jacobian_euler", "jacobian_det", "jacobian_cond", "inverse_condition",
           "jacobian_measures", "singular_values3", "dexterity"]


def jacobian(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Jacobian ``J`` with ``d_dot = J @ w`` (Eq. 5).

    Differentiating Eq. 1, ``d_i w_i x s_i + d_dot_i s_i = w x b_i`` (Eq. 4); the dot
    product with ``s_i`` gives ``d_dot_i = (b_i x s_i) . w`` (Eq. 5).  Here ``b_i`` is
    measured from **P** (the rotation centre), not from O as the paper's text
    says: only from P is ``w x b_i`` the velocity of B_i.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad.

    Returns
    -------
    J : ndarray, shape (..., 3, 3), m
        Row i is ``(b_i x s_i)^T``; ``w`` is the platform angular velocity in the
        base frame (rad/s) and ``d_dot`` the leg speeds (m/s).
    """
    if type(design) is Design:
        x = angles3_or_none(q)
        if x is not None:  # one pose: one compiled call, bit-identical to the batch (docs/architecture.md)
            out = np.empty((3, 3))
            if _single.jacobian_one(x, design.packed_geometry, out) == _single.OK:
                return out
    g = leg_geometry(design, q)
    return np.cross(g.b, g.s)


def jacobian_euler(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Jacobian in Euler-rate form, ``d_dot = J(q) @ E(q) @ q_dot``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad

    Returns
    -------
    J_q : ndarray, shape (..., 3, 3), m/rad
    """
    as_design(design)
    q = as_angles(q, "q")
    return jacobian(design, q) @ euler_rate_matrix_unchecked(q)


def jacobian_det(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Determinant of :func:`jacobian`, ``(..., 3) -> (...)``, m^3.  Zero on the singular set."""
    return np.linalg.det(jacobian(design, q))


def jacobian_cond(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """2-norm condition number of :func:`jacobian`, ``(..., 3) -> (...)``; ``inf`` where singular."""
    sv = np.linalg.svd(jacobian(design, q), compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(sv[..., -1] > 0.0, sv[..., 0] / np.where(sv[..., -1] > 0, sv[..., -1], 1.0), np.inf)


def inverse_condition(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Inverse condition number ``sigma_min / sigma_max`` of :func:`jacobian`, in ``[0, 1]``; 0 where singular.

    Bounded and finite everywhere, which makes it the dexterity measure of choice
    for maps and optimisation.  ``(..., 3) -> (...)``.
    """
    sv = np.linalg.svd(jacobian(design, q), compute_uv=False)
    return sv[..., -1] / sv[..., 0]


def singular_values3(J: ArrayLike) -> NDArray[np.float64]:
    """Singular values of 3x3 matrices by a closed form accurate near singularity (``_core.measures``).

    Parameters
    ----------
    J : array_like, shape (..., 3, 3)

    Returns
    -------
    sv : ndarray, shape (..., 3)
        ``sigma_1 >= sigma_2 >= sigma_3 >= 0`` (the values ``np.linalg.svd`` gives).
    """
    J = as_matrices(J, "J", 3, 3)
    flat = np.ascontiguousarray(J.reshape(-1, 3, 3))
    # The closed form squares the entries: matrices of extreme magnitude are scaled by a power of
    # two first (exact) and the values scaled back; the usual magnitudes take the path untouched.
    big = np.max(np.abs(flat), axis=(1, 2), initial=0.0)
    scale = pow2_scale(big)
    if scale is not None:
        flat = flat / scale[:, None, None]
    sv = np.empty((flat.shape[0], 3))
    det = np.empty(flat.shape[0])
    measures.sv3_batch(flat, sv, det)
    if scale is not None:
        sv *= scale[:, None]
    return sv.reshape(J.shape[:-2] + (3,))


def jacobian_measures(design: Design, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``det J`` (m^3) and the inverse condition number of Eq. 5's Jacobian at poses ``q``.

    The compiled equivalent of ``(pw.jacobian_det(design, q), pw.inverse_condition(design, q))``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad

    Returns
    -------
    det : ndarray, shape (...), m^3
    inverse_condition : ndarray, shape (...), in [0, 1]
    """
    as_design(design)
    q = as_angles(q, "q")
    flat = np.ascontiguousarray(q.reshape(-1, 3))
    det = np.empty(flat.shape[0])
    ic = np.empty(flat.shape[0])
    measures.measures_points(flat, design.packed_geometry, det, ic)
    shp = q.shape[:-1]
    return det.reshape(shp), ic.reshape(shp)


def dexterity(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Inverse condition number ``sigma_min / sigma_max`` of the Jacobian (Eq. 5), ``(..., 3) -> (...)``."""
    return jacobian_measures(design, q)[1]
