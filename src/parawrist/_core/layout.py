"""Packed layouts between the public wrappers and the compiled kernels (internal).

Every array a kernel receives in packed form is laid out here, once, and built by the
``pack_*`` function next to its layout; kernels read it through the named indices (numba
freezes module-level integers into compile-time constants, so ``lims[D_MAX]`` costs
nothing).  Plain float64 arrays rather than named tuples: a tuple argument costs about
1 us of numba dispatch per call, which would double the cost of one ``pw.fk`` solve.

Design geometry, ``(GEOMETRY_ROWS, 3)`` m (:attr:`parawrist.Design.packed_geometry`)
    rows 0-2 ``a`` (base joints A_i), rows 3-5 ``b`` (platform joints B_i in the platform
    frame), row 6 ``p`` (the rotation centre P); read with :func:`geometry`.
Newton options, ``(NEWTON_SIZE,)`` (:class:`parawrist.NewtonOptions`)
    ``[TOL] m, [MAX_ITER] (an integer stored as float), [MAX_STEP] rad, [SING_TOL], [MU0]``.
Feasibility limits, ``(LIMITS_SIZE,)`` (:func:`parawrist.workspace.feasibility.limits_vector`)
    ``[D_MIN], [D_MAX]`` the stroke, m; ``[COS_BETA_BASE], [COS_BETA_PLATFORM]`` the cosines
    of the joint-angle limits; ``[CYL_LENGTH], [PIS_LENGTH]`` the tube lengths, m;
    ``[CYL_RADIUS], [PIS_RADIUS], [MAST_RADIUS]`` the outer radii, m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import njit_inline

# --- design geometry --------------------------------------------------------------------------
GEOMETRY_ROWS = 7


def pack_geometry(a: ArrayLike, b: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """``a`` (3, 3), ``b`` (3, 3), ``p`` (3,) -> the read-only ``(GEOMETRY_ROWS, 3)`` pack."""
    g = np.empty((GEOMETRY_ROWS, 3))
    g[0:3] = a
    g[3:6] = b
    g[6] = p
    g.setflags(write=False)
    return g


@njit_inline
def geometry(g):
    """Views ``(a, b, p)`` of a geometry pack."""
    return g[0:3], g[3:6], g[6]


# --- Newton options ---------------------------------------------------------------------------
TOL, MAX_ITER, MAX_STEP, SING_TOL, MU0 = 0, 1, 2, 3, 4
NEWTON_SIZE = 5


def pack_newton(tol: float, max_iter: int, max_step: float, sing_tol: float, mu0: float) -> NDArray[np.float64]:
    """The read-only ``(NEWTON_SIZE,)`` options pack."""
    o = np.empty(NEWTON_SIZE)
    o[TOL], o[MAX_ITER], o[MAX_STEP], o[SING_TOL], o[MU0] = tol, max_iter, max_step, sing_tol, mu0
    o.setflags(write=False)
    return o


# --- feasibility limits -----------------------------------------------------------------------
D_MIN, D_MAX, COS_BETA_BASE, COS_BETA_PLATFORM = 0, 1, 2, 3
CYL_LENGTH, PIS_LENGTH, CYL_RADIUS, PIS_RADIUS, MAST_RADIUS = 4, 5, 6, 7, 8
LIMITS_SIZE = 9


def pack_limits(stroke: tuple[float, float], beta: tuple[float, float], cylinder_length: float,
                piston_length: float, cylinder_radius: float, piston_radius: float,
                mast_radius: float) -> NDArray[np.float64]:
    """The ``(LIMITS_SIZE,)`` limits pack (``beta`` in rad; the pack holds its cosines)."""
    lims = np.empty(LIMITS_SIZE)
    lims[D_MIN], lims[D_MAX] = stroke
    lims[COS_BETA_BASE], lims[COS_BETA_PLATFORM] = np.cos(beta[0]), np.cos(beta[1])
    lims[CYL_LENGTH], lims[PIS_LENGTH] = cylinder_length, piston_length
    lims[CYL_RADIUS], lims[PIS_RADIUS], lims[MAST_RADIUS] = cylinder_radius, piston_radius, mast_radius
    return lims


__all__ = [
    "GEOMETRY_ROWS", "pack_geometry", "geometry",
    "TOL", "MAX_ITER", "MAX_STEP", "SING_TOL", "MU0", "NEWTON_SIZE", "pack_newton",
    "D_MIN", "D_MAX", "COS_BETA_BASE", "COS_BETA_PLATFORM", "CYL_LENGTH", "PIS_LENGTH",
    "CYL_RADIUS", "PIS_RADIUS", "MAST_RADIUS", "LIMITS_SIZE", "pack_limits",
]
