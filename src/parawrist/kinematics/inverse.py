"""Inverse kinematics of the 3-SPS-1S wrist (paper §3, Eq. 1-2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._core import newton
from .._core import single as _single
from .._validate import angles3_or_none, as_angles
from ..design import Design, as_design
from ..rotations import rotation_unchecked

__all__ = ["LegGeometry", "leg_geometry", "ik"]


class LegGeometry(NamedTuple):
    """Leg vectors of a batch of poses (all arrays in the base frame).

    Attributes
    ----------
    R : ndarray (..., 3, 3)
        Platform rotation.
    b : ndarray (..., 3, 3), m
        Row i: ``b_i = R b_i^P``, the vector from P to B_i.
    L : ndarray (..., 3, 3), m
        Row i: the leg vector ``A_i B_i = p + R b_i^P - a_i`` (Eq. 1).
    d : ndarray (..., 3), m
        Leg lengths ``|A_i B_i|``.
    s : ndarray (..., 3, 3)
        Row i: the unit vector ``s_i`` from A_i to B_i.
    """

    R: np.ndarray
    b: np.ndarray
    L: np.ndarray
    d: np.ndarray
    s: np.ndarray


def leg_geometry(design: Design, q: ArrayLike) -> LegGeometry:
    """Leg vectors, lengths and unit vectors (Eq. 1).

    ``A_iB_i = p + R b_i - a_i``, with ``p = (0, 0, h)``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad.

    Returns
    -------
    LegGeometry
        Arrays of shape (..., 3, 3) (row i = leg i) and (..., 3).
    """
    as_design(design)
    q = as_angles(q, "q")
    R = rotation_unchecked(q)
    b = np.einsum("...jk,ik->...ij", R, design.b)
    L = design.p + b - design.a
    d = np.linalg.norm(L, axis=-1)
    s = L / d[..., None]
    return LegGeometry(R, b, L, d, s)


def ik(design: Design, q: ArrayLike) -> NDArray[np.float64]:
    """Leg lengths that put the platform at orientation ``q`` (Eq. 2).

    ``d_i = sqrt((b_xi - a_xi)^2 + (b_yi - a_yi)^2 + (b_zi + h)^2)``, ``b_i = R b_i^P``.

    Parameters
    ----------
    design : Design
    q : array_like, shape (..., 3)
        ``[roll, pitch, yaw]``, rad, ``|angle| <= MAX_POSE_ANGLE`` (1e6; :func:`parawrist._validate.as_angles`).

    Returns
    -------
    d : ndarray, shape (..., 3), m
        Leg lengths (joint centre to joint centre).  They are not checked against
        the stroke: use :func:`parawrist.feasible` for that.
    """
    if type(design) is not Design:  # the exact-type test first: the hot path pays ~30 ns
        as_design(design)
    x = angles3_or_none(q)
    if x is not None:  # one pose: one compiled call, bit-identical to the batch (docs/architecture.md)
        out = np.empty(3)
        if _single.ik_one(x, design.packed_geometry, out) == _single.OK:
            return out
    q = as_angles(q, "q")
    flat = np.ascontiguousarray(q.reshape(-1, 3))
    out = np.empty_like(flat)
    newton.ik_batch(flat, design.packed_geometry, out)
    return out.reshape(q.shape)
