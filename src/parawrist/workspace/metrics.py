"""Workspace metrics (paper §5, §6): volume, Eq. 3 ranges, pointing, dexterity, singularity distance.

:func:`workspace_metrics` turns a :class:`~parawrist.workspace.maps.WorkspaceMap`
into a flat dict of plain numbers (SI units, radians); the keys and their units
are listed in its docstring and in ``docs/workspace.md``.

Dexterity is the inverse condition number ``sigma_min / sigma_max`` of the
Jacobian of Eq. 5 (``d_dot = J w``), in ``[0, 1]`` (0 = singular, 1 = isotropic).
A 1 deg map holds a few million reachable nodes, so the singular values come
from a compiled closed form (:func:`singular_values3`) rather than one LAPACK
SVD per node:

* ``lambda_1``, the largest eigenvalue of ``A = J^T J``, by the trigonometric
  formula for a symmetric 3x3 matrix (O. K. Smith, Comm. ACM 4(4), 1961);
  relative error ~ machine epsilon;
* ``lambda_2 lambda_3 = det(J)^2 / lambda_1`` and
  ``lambda_2 + lambda_3 = (||cof J||_F^2 - lambda_2 lambda_3) / lambda_1`` (the second
  invariant of ``A`` is the squared Frobenius norm of the cofactor matrix of ``J``),
  solved as a quadratic with the cancellation-free root
  ``lambda_3 = (lambda_2 lambda_3) / lambda_2``.  Because ``det J`` and the cofactors
  are computed from ``J`` itself, ``sigma_2`` and ``sigma_min`` keep their *relative*
  accuracy near a singularity (an eigenvalue solver of ``J^T J`` alone would floor
  ``sigma_min`` at ``sqrt(eps) sigma_max`` ~ 1e-8 sigma_max).

Singularity distance.  ``det J`` is one scalar on the 3-D space of orientations;
it changes sign across the singular surface (``kinematics/singularity.py``).  On
the map's grid a node is *singular* when ``|det J| / rp^3 < singular_tol``
(``|det J| <= rp^3`` by Hadamard's bound, so this is a dimensionless measure),
or when ``det J`` changes sign between it and a face neighbour and its ``|det J|``
is the smaller of the two (the node nearer the zero surface).  Singular nodes
are looked for in the **whole roll x pitch x yaw box**, feasible or not (the
Jacobian is defined everywhere, and a singularity just outside the workspace
still degrades the conditioning inside it).  The distance of a node is then the
Euclidean distance, in the **Euler-angle box metric**
``sqrt(d_roll^2 + d_pitch^2 + d_yaw^2)`` (rad; roll and yaw wrap around where the
grid spans the full circle), to the nearest singular node (an exact separable
distance transform; :func:`scipy.ndimage.distance_transform_edt` with
``sampling = step`` where no axis wraps).  It is
*not* the geodesic (rotation-angle) distance on SO(3); the two agree to first
order near home and differ where ``cos(pitch)`` is far from 1.  The singular
surface is located to one grid step, so every distance is uncertain by about one
step (a reported 0 means "within one step of a singularity").
"""

from __future__ import annotations

import math
import os

import numba as nb
import numpy as np

from .._validate import as_vectors
from ..design import Design
from ..kinematics._kernels import euler_to_matrix, leg_jacobian
from .maps import SO3_VOLUME, EulerGrid, WorkspaceMap, angle_ranges, run_chunks

__all__ = [
    "workspace_metrics", "singular_values3", "jacobian_measures", "dexterity",
    "det_grid", "singular_nodes", "singularity_distance",
    "SINGULAR_TOL", "CLEAR_ANGLE", "VOLUME_METRICS",
]

#: Default threshold on ``|det J| / rp^3`` below which a node is singular outright.  On the
#: paper's singular line it is < 1e-15 (rounding); one degree away it is ~ 3e-7
#: (``det J(roll, 0, 0)`` is cubic in roll), so 1e-9 separates the two with room to spare.
SINGULAR_TOL = 1e-9
#: A node farther than this from every singular node counts as "clear" (brief: 5 deg), rad.
CLEAR_ANGLE = math.radians(5.0)
#: The metrics that measure the size of the workspace (higher = bigger).
VOLUME_METRICS = ("reachable_fraction", "haar_fraction", "pointing_coverage")
#: Bisection tolerance of the refined D ranges, rad.
_REFINE_TOL = 1e-6

_JIT = dict(cache=True, nogil=True)


# ---------------------------------------------------------------------------- compiled kernels
@nb.njit(**_JIT)
def _sv3(J):
    """Singular values ``(s1 >= s2 >= s3)`` and ``det`` of one 3x3 matrix (see the module docstring)."""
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


@nb.njit(**_JIT)
def _sv3_batch(Js, out_sv, out_det):
    for k in range(Js.shape[0]):
        s1, s2, s3, d = _sv3(Js[k])
        out_sv[k, 0] = s1
        out_sv[k, 1] = s2
        out_sv[k, 2] = s3
        out_det[k] = d


@nb.njit(**_JIT)
def _jacobian_at(roll, pitch, yaw, a, b, p, J, S):
    """Fill ``J`` (3, 3) with Eq. 5 at one pose (``S``: (4, 3) scratch)."""
    euler_to_matrix(roll, pitch, yaw, S[0:3])
    leg_jacobian(S[0:3], a, b, p, J, S[3])


@nb.njit(**_JIT)
def _measures_points(q, a, b, p, out_det, out_ic):
    """det J and sigma_min / sigma_max at poses ``q`` (n, 3)."""
    J = np.empty((3, 3))
    S = np.empty((4, 3))
    for k in range(q.shape[0]):
        _jacobian_at(q[k, 0], q[k, 1], q[k, 2], a, b, p, J, S)
        s1, s2, s3, d = _sv3(J)
        out_det[k] = d
        out_ic[k] = s3 / s1 if s1 > 0.0 else 0.0


@nb.njit(**_JIT)
def _det_grid(roll, pitch, yaw, a, b, p, out):
    """det J on the grid ``roll x pitch x yaw`` into ``out`` (nr, np, ny)."""
    J = np.empty((3, 3))
    S = np.empty((4, 3))
    for i in range(roll.size):
        for j in range(pitch.size):
            for k in range(yaw.size):
                _jacobian_at(roll[i], pitch[j], yaw[k], a, b, p, J, S)
                out[i, j, k] = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
                                - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
                                + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))


# ---------------------------------------------------------------------------- public helpers
def singular_values3(J) -> np.ndarray:
    """Singular values of 3x3 matrices by the closed form of the module docstring.

    Parameters
    ----------
    J : array_like, shape (..., 3, 3)

    Returns
    -------
    sv : ndarray, shape (..., 3)
        ``sigma_1 >= sigma_2 >= sigma_3 >= 0`` (the values ``np.linalg.svd`` gives).
    """
    J = np.asarray(J, dtype=np.float64)
    if J.ndim < 2 or J.shape[-2:] != (3, 3):
        raise ValueError(f"J: expected shape (..., 3, 3), got {J.shape}")
    flat = np.ascontiguousarray(J.reshape(-1, 3, 3))
    sv = np.empty((flat.shape[0], 3))
    det = np.empty(flat.shape[0])
    _sv3_batch(flat, sv, det)
    return sv.reshape(J.shape[:-2] + (3,))


def jacobian_measures(design: Design, q) -> tuple[np.ndarray, np.ndarray]:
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
    q = as_vectors(q, "q")
    flat = np.ascontiguousarray(q.reshape(-1, 3))
    det = np.empty(flat.shape[0])
    ic = np.empty(flat.shape[0])
    _measures_points(flat, design.a, design.b, design.p, det, ic)
    shp = q.shape[:-1]
    return det.reshape(shp), ic.reshape(shp)


def dexterity(design: Design, q) -> np.ndarray:
    """Inverse condition number ``sigma_min / sigma_max`` of the Jacobian (Eq. 5), ``(..., 3) -> (...)``."""
    return jacobian_measures(design, q)[1]


def _workers(workers) -> int:
    w = (os.cpu_count() or 1) if workers is None else int(workers)
    if w < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    return w


def det_grid(design: Design, grid: EulerGrid, *, workers: int | None = None) -> np.ndarray:
    """``det J`` (m^3) on every node of ``grid``, shape ``grid.shape`` (threads over roll slices)."""
    workers = _workers(workers)
    out = np.empty(grid.shape)
    a, b, p = design.a, design.b, design.p

    def work(lo, hi):  # a block of roll slices
        blk = np.empty((hi - lo,) + grid.shape[1:])
        _det_grid(np.ascontiguousarray(grid.roll[lo:hi]), grid.pitch, grid.yaw, a, b, p, blk)
        out[lo:hi] = blk

    run_chunks(grid.roll.size, work, workers=workers, per_worker=4)
    return out


def singular_nodes(det: np.ndarray, grid: EulerGrid, rp: float, *, singular_tol: float = SINGULAR_TOL) -> np.ndarray:
    """Grid nodes on (within one step of) the singular surface ``det J = 0``.

    A node is singular when ``|det| / rp^3 < singular_tol``, or when ``det`` changes
    sign between it and a face neighbour and its ``|det|`` is the smaller of the
    pair.  Roll and yaw neighbours wrap around where the grid spans the full circle.

    Parameters
    ----------
    det : ndarray, shape grid.shape, m^3
    grid : EulerGrid
    rp : float, m
        Platform radius (scale of ``det``: ``|det J| <= rp^3``).
    singular_tol : float
        Threshold on ``|det| / rp^3``.

    Returns
    -------
    ndarray bool, shape grid.shape
    """
    mag = np.abs(det)
    sing = mag < singular_tol * rp**3
    pos = det >= 0.0
    wrap = {0: grid.periodic[0], 1: False, 2: grid.periodic[1]}
    for ax in range(3):
        n = det.shape[ax]
        if n < 2:
            continue
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[ax], hi[ax] = slice(0, n - 1), slice(1, n)
        lo, hi = tuple(lo), tuple(hi)
        change = pos[lo] != pos[hi]
        first = mag[lo] <= mag[hi]
        sing[lo] |= change & first
        sing[hi] |= change & ~first
        if wrap[ax]:
            a = [slice(None)] * 3
            z = [slice(None)] * 3
            a[ax], z[ax] = n - 1, 0
            a, z = tuple(a), tuple(z)
            change = pos[a] != pos[z]
            first = mag[a] <= mag[z]
            sing[a] |= change & first
            sing[z] |= change & ~first
    return sing


def singularity_distance(singular: np.ndarray, grid: EulerGrid, *, workers: int | None = None) -> np.ndarray:
    """Euler-box distance (rad) from every node to the nearest singular node.

    The metric is ``sqrt(d_roll^2 + d_pitch^2 + d_yaw^2)`` on the grid (not the
    SO(3) geodesic), with roll / yaw wrapping where the grid spans the full
    circle.  Exact on the grid (the separable squared-distance transform of
    Felzenszwalb & Huttenlocher, Theory of Computing 8, 2012, one axis at a time;
    a periodic axis is transformed on its line repeated three times), so it equals
    :func:`scipy.ndimage.distance_transform_edt` with ``sampling = step`` where no
    axis wraps; within about one step of the distance to the true singular surface.

    Parameters
    ----------
    singular : ndarray bool, shape grid.shape
    grid : EulerGrid
    workers : int, optional
        Threads (default: every core).

    Returns
    -------
    dist : ndarray, shape grid.shape, rad
        ``inf`` everywhere if no node is singular.
    """
    singular = np.asarray(singular, dtype=bool)
    if singular.shape != grid.shape:
        raise ValueError(f"singular: expected shape {grid.shape}, got {singular.shape}")
    if not singular.any():
        return np.full(singular.shape, np.inf)
    workers = _workers(workers)
    sq = np.where(singular, 0.0, np.inf)
    periodic = (grid.periodic[0], False, grid.periodic[1])
    # Yaw lines first (contiguous), then pitch, then roll; each pass splits its lines among threads.
    for axis, outer in ((2, 0), (1, 0), (0, 1)):
        def work(lo, hi, axis=axis):
            _edt_pass(sq, axis, periodic[axis], lo, hi)

        run_chunks(sq.shape[outer], work, workers=workers, per_worker=4)
    np.sqrt(sq, out=sq)
    sq *= grid.step
    return sq


@nb.njit(**_JIT)
def _dt1(f, n, d, v, z):
    """1-D squared distance transform ``d[p] = min_q (p - q)^2 + f[q]`` (lower envelope of parabolas)."""
    k = -1
    for q in range(n):
        fq = f[q]
        if fq == np.inf:
            continue
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -np.inf
            z[1] = np.inf
            continue
        while True:
            r = v[k]
            s = ((fq + q * q) - (f[r] + r * r)) / (2.0 * (q - r))
            if s <= z[k]:
                k -= 1  # z[0] = -inf stops this at k = 0
            else:
                break
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    if k < 0:
        for p in range(n):
            d[p] = np.inf
        return
    k = 0
    for p in range(n):
        while z[k + 1] < p:
            k += 1
        r = v[k]
        d[p] = (p - r) * (p - r) + f[r]


@nb.njit(**_JIT)
def _edt_pass(sq, axis, periodic, lo, hi):
    """Transform, in place, every line of ``sq`` along ``axis`` whose outer index lies in [lo, hi)."""
    n = sq.shape[axis]
    m = 3 * n if periodic else n
    f = np.empty(m)
    d = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    n0, n1, n2 = sq.shape
    if axis == 2:
        for i in range(lo, hi):
            for j in range(n1):
                for t in range(m):
                    f[t] = sq[i, j, t % n]
                _dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[i, j, t] = d[t + off]
    elif axis == 1:
        for i in range(lo, hi):
            for k in range(n2):
                for t in range(m):
                    f[t] = sq[i, t % n, k]
                _dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[i, t, k] = d[t + off]
    else:
        for j in range(lo, hi):
            for k in range(n2):
                for t in range(m):
                    f[t] = sq[t % n, j, k]
                _dt1(f, m, d, v, z)
                off = n if periodic else 0
                for t in range(n):
                    sq[t, j, k] = d[t + off]


# ---------------------------------------------------------------------------- the metrics
def _f(x) -> float:
    return float(x)


def workspace_metrics(wmap: WorkspaceMap, *, singular_tol: float = SINGULAR_TOL, clear_angle: float = CLEAR_ANGLE,
                      workers: int | None = None) -> dict:
    """Every workspace metric of a map, as a flat dict of plain numbers.

    Parameters
    ----------
    wmap : WorkspaceMap
    singular_tol : float
        Threshold on ``|det J| / rp^3`` for a node to be singular outright (the sign-change
        rule of :func:`singular_nodes` catches the rest).
    clear_angle : float, rad
        Distance from every singularity beyond which a node counts as clear (default 5 deg).
    workers : int, optional
        Threads for the ``det J`` grid (default: every core).

    Returns
    -------
    dict
        Volume (the workspace = feasible nodes connected to home):

        * ``reachable_fraction`` -- share of the nodes of the whole roll x pitch x yaw box
          (Euler-box measure) in the workspace, in [0, 1]; ``feasible_fraction`` counts every
          feasible node, connected or not;
        * ``haar_fraction`` -- share of SO(3) by its uniform (Haar) measure, in [0, 1];
          ``haar_volume`` -- the same as ``integral cos(pitch) d roll d pitch d yaw``, rad^3
          (SO(3) = 8 pi^2 = 78.96 rad^3); ``box_volume`` -- Euler-box volume, rad^3;
        * ``pointing_coverage`` -- solid angle of the reachable barrel directions ``u = R e_x``,
          sr; ``pointing_fraction`` -- the same over 4 pi.

        Eq. 3 ranges (one angle moved from home, the others at zero): ``D_roll``, ``D_pitch``,
        ``D_yaw`` and the limits ``roll_min`` ... ``yaw_max`` (rad) walked with the map's step
        and no refinement (so they agree with the map's axis lines), and ``D_*_refined``
        (bisected to 1e-6 rad).

        Dexterity over the reachable nodes (inverse condition number of J, in [0, 1]):
        ``dexterity_mean``, ``dexterity_min`` (the worst), ``dexterity_p10`` (10th percentile),
        ``dexterity_mean_haar`` (mean weighted by cos(pitch)).

        Singularities (see the module docstring; Euler-box metric, resolution one step):
        ``singular_distance_home`` and ``singular_distance_mean`` (rad; None if no node of the
        box is singular), ``singular_clear_fraction`` (share of the reachable nodes farther
        than ``clear_angle`` from every singular node; 1.0 if none is singular),
        ``singular_node_fraction`` (share of the reachable nodes that are singular).

        Bookkeeping: ``step`` (rad), ``reachable_nodes``, ``grid_nodes``, ``clear_angle`` (rad).

    Notes
    -----
    On a custom grid smaller than the whole box (``EulerGrid.make(step, roll_max=...)``) the
    fractions are of that grid, singular nodes are looked for inside it only, and the Eq. 3
    ranges are still walked up to +-180 / +-90 deg.
    """
    if not (np.isfinite(singular_tol) and singular_tol >= 0.0):
        raise ValueError(f"singular_tol: must be a finite number >= 0, got {singular_tol!r}")
    if not (np.isfinite(clear_angle) and clear_angle >= 0.0):
        raise ValueError(f"clear_angle: must be a finite angle >= 0 rad, got {clear_angle!r}")
    design, grid, reach = wmap.design, wmap.grid, wmap.reachable
    step = grid.step
    n_reach = int(reach.sum())
    out: dict = {
        "step": _f(step),
        "grid_nodes": int(reach.size),
        "reachable_nodes": n_reach,
        "reachable_fraction": _f(wmap.reachable_fraction),
        "feasible_fraction": _f(wmap.feasible.mean()),
        "haar_fraction": _f(wmap.haar_fraction),
        "haar_volume": _f(wmap.haar_fraction * SO3_VOLUME),
        "box_volume": _f(n_reach * step**3),
        "pointing_coverage": _f(wmap.pointing_coverage),
        "pointing_fraction": _f(wmap.pointing_coverage / (4.0 * math.pi)),
    }

    # Eq. 3 ranges, walked with the map's own step (no refinement) and refined.
    coarse = angle_ranges(design, step=step, refine_tol=0.0)
    fine = angle_ranges(design, step=step, refine_tol=_REFINE_TOL)
    for i, k in enumerate(("roll", "pitch", "yaw")):
        out[f"D_{k}"] = _f(coarse["D"][i])
        out[f"{k}_min"], out[f"{k}_max"] = _f(coarse[k][0]), _f(coarse[k][1])
    for i, k in enumerate(("roll", "pitch", "yaw")):
        out[f"D_{k}_refined"] = _f(fine["D"][i])

    # Dexterity over the reachable nodes.
    pts = grid.points(reach)
    _, ic = jacobian_measures(design, pts)
    if ic.size:
        w = np.cos(pts[:, 1])
        out["dexterity_mean"] = _f(ic.mean())
        out["dexterity_min"] = _f(ic.min())
        out["dexterity_p10"] = _f(np.percentile(ic, 10.0))
        out["dexterity_mean_haar"] = _f(np.sum(ic * w) / np.sum(w))
    else:  # unreachable by construction (a map's home is feasible), kept finite anyway
        out.update(dexterity_mean=0.0, dexterity_min=0.0, dexterity_p10=0.0, dexterity_mean_haar=0.0)

    # Distance to the nearest singular node.
    det = det_grid(design, grid, workers=workers)
    sing = singular_nodes(det, grid, design.rp, singular_tol=singular_tol)
    del det
    dist = singularity_distance(sing, grid, workers=workers)
    d_reach = dist[reach]
    if np.isfinite(d_reach).all() and d_reach.size:
        out["singular_distance_home"] = _f(dist[grid.home_index])
        out["singular_distance_mean"] = _f(d_reach.mean())
        out["singular_clear_fraction"] = _f(np.mean(d_reach > clear_angle))
    else:  # no singular node anywhere in the box
        out["singular_distance_home"] = None
        out["singular_distance_mean"] = None
        out["singular_clear_fraction"] = 1.0
    out["singular_node_fraction"] = _f(sing[reach].mean()) if n_reach else 0.0
    out["clear_angle"] = _f(clear_angle)
    return out
