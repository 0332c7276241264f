"""Velocity kinematics: the Jacobian of paper §6 (Eq. 4-5) and its conditioning."""

from __future__ import annotations

import numpy as np

from .._validate import as_vectors
from ..design import Design
from ..rotations import _euler_rate_matrix
from .inverse import leg_geometry

__all__ = ["jacobian", "jacobian_euler", "jacobian_det", "jacobian_cond", "inverse_condition"]


def jacobian(design: Design, q) -> np.ndarray:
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
    g = leg_geometry(design, q)
    return np.cross(g.b, g.s)


def jacobian_euler(design: Design, q) -> np.ndarray:
    """Jacobian in Euler-rate form, ``d_dot = J(q) @ E(q) @ q_dot``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3), rad

    Returns
    -------
    J_q : ndarray, shape (..., 3, 3), m/rad
    """
    q = as_vectors(q, "q")
    return jacobian(design, q) @ _euler_rate_matrix(q)


def jacobian_det(design: Design, q) -> np.ndarray:
    """Determinant of :func:`jacobian`, ``(..., 3) -> (...)``, m^3.  Zero on the singular set."""
    return np.linalg.det(jacobian(design, q))


def jacobian_cond(design: Design, q) -> np.ndarray:
    """2-norm condition number of :func:`jacobian`, ``(..., 3) -> (...)``; ``inf`` where singular."""
    sv = np.linalg.svd(jacobian(design, q), compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(sv[..., -1] > 0.0, sv[..., 0] / np.where(sv[..., -1] > 0, sv[..., -1], 1.0), np.inf)


def inverse_condition(design: Design, q) -> np.ndarray:
    """Inverse condition number ``sigma_min / sigma_max`` of :func:`jacobian`, in ``[0, 1]``; 0 where singular.

    Bounded and finite everywhere, which makes it the dexterity measure of choice
    for maps and optimisation.  ``(..., 3) -> (...)``.
    """
    sv = np.linalg.svd(jacobian(design, q), compute_uv=False)
    return sv[..., -1] / sv[..., 0]
