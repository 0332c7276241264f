"""Workspace metrics (paper §5, §6): volume, Eq. 3 ranges, pointing, dexterity, singularity distance.

:func:`workspace_metrics` turns a :class:`~parawrist.workspace.maps.WorkspaceMap`
into a flat dict of plain numbers (SI units, radians); the keys and their units
are listed in its docstring and in ``docs/workspace.md``.

Dexterity is the inverse condition number ``sigma_min / sigma_max`` of the Jacobian of Eq. 5
(:func:`parawrist.kinematics.jacobian.jacobian_measures`, a compiled closed form; re-exported
here for the modules that still import it from the workspace).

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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._core import grids, measures
from .._validate import MetricsRecord, bounded, instance_of
from ..design import Design
from ..kinematics.jacobian import dexterity, jacobian_measures, singular_values3
from ..tolerances import SINGULAR_DET
from .maps import SO3_VOLUME, EulerGrid, WorkspaceMap, angle_ranges, check_grid, run_chunks, thread_count

__all__ = [
    "workspace_metrics", "WorkspaceMetrics", "singular_values3", "jacobian_measures", "dexterity",
    "det_grid", "singular_nodes", "singularity_distance",
    "SINGULAR_TOL", "CLEAR_ANGLE", "VOLUME_METRICS",
]

#: Default threshold on ``|det J| / rp^3`` below which a node is singular outright
#: (:data:`parawrist.tolerances.SINGULAR_DET`).
SINGULAR_TOL = SINGULAR_DET
#: A node farther than this from every singular node counts as "clear" (brief: 5 deg), rad.
CLEAR_ANGLE = math.radians(5.0)
#: The metrics that measure the size of the workspace (higher = bigger).
VOLUME_METRICS = ("reachable_fraction", "haar_fraction", "pointing_coverage")
#: Bisection tolerance of the refined D ranges, rad.
_REFINE_TOL = 1e-6


def det_grid(design: Design, grid: EulerGrid, *, workers: int | None = None) -> NDArray[np.float64]:
    """``det J`` (m^3) on every node of ``grid``, shape ``grid.shape`` (threads over roll slices)."""
    workers = thread_count(workers)
    out = np.empty(grid.shape)
    geom = design.packed_geometry

    def work(lo: int, hi: int) -> None:  # a block of roll slices
        blk = np.empty((hi - lo,) + grid.shape[1:])
        measures.det_grid(np.ascontiguousarray(grid.roll[lo:hi]), grid.pitch, grid.yaw, geom, blk)
        out[lo:hi] = blk

    run_chunks(grid.roll.size, work, workers=workers, per_worker=4)
    return out


def _along(axis: int, index: int | slice) -> tuple[int | slice, ...]:
    """A 3-D index that takes ``index`` on ``axis`` and everything on the other two."""
    return tuple(index if ax == axis else slice(None) for ax in range(3))


def singular_nodes(det: NDArray[np.float64], grid: EulerGrid, rp: float, *,
                   singular_tol: float = SINGULAR_TOL) -> NDArray[np.bool_]:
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
        lo = _along(ax, slice(0, n - 1))
        hi = _along(ax, slice(1, n))
        change = pos[lo] != pos[hi]
        first = mag[lo] <= mag[hi]
        sing[lo] |= change & first
        sing[hi] |= change & ~first
        if wrap[ax]:
            a = _along(ax, n - 1)
            z = _along(ax, 0)
            change = pos[a] != pos[z]
            first = mag[a] <= mag[z]
            sing[a] |= change & first
            sing[z] |= change & ~first
    return sing


def singularity_distance(singular: NDArray[np.bool_], grid: EulerGrid, *,
                         workers: int | None = None) -> NDArray[np.float64]:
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
    workers = thread_count(workers)
    sq = np.where(singular, 0.0, np.inf)
    periodic = (grid.periodic[0], False, grid.periodic[1])
    # Yaw lines first (contiguous), then pitch, then roll; each pass splits its lines among threads.
    for axis, outer in ((2, 0), (1, 0), (0, 1)):
        def work(lo: int, hi: int, axis: int = axis) -> None:
            grids.edt_pass(sq, axis, periodic[axis], lo, hi)

        run_chunks(sq.shape[outer], work, workers=workers, per_worker=4)
    np.sqrt(sq, out=sq)
    sq *= grid.step
    return sq


# ---------------------------------------------------------------------------- the metrics
def _f(x: float) -> float:
    return float(x)


@dataclass(frozen=True, eq=False)
class WorkspaceMetrics(MetricsRecord):
    """Every metric of one workspace map (SI units, rad); also a read-only dict of the same keys.

    The fields and their units are those listed in :func:`workspace_metrics`; :meth:`to_dict`
    gives the JSON form (``metrics.json``).
    """

    step: float
    grid_nodes: int
    reachable_nodes: int
    reachable_fraction: float
    feasible_fraction: float
    haar_fraction: float
    haar_volume: float
    box_volume: float
    pointing_coverage: float
    pointing_fraction: float
    D_roll: float
    roll_min: float
    roll_max: float
    D_pitch: float
    pitch_min: float
    pitch_max: float
    D_yaw: float
    yaw_min: float
    yaw_max: float
    D_roll_refined: float
    D_pitch_refined: float
    D_yaw_refined: float
    dexterity_mean: float
    dexterity_min: float
    dexterity_p10: float
    dexterity_mean_haar: float
    singular_distance_home: float | None
    singular_distance_mean: float | None
    singular_clear_fraction: float
    singular_node_fraction: float
    clear_angle: float


def workspace_metrics(wmap: WorkspaceMap, *, singular_tol: float = SINGULAR_TOL, clear_angle: float = CLEAR_ANGLE,
                      workers: int | None = None) -> WorkspaceMetrics:
    """Every workspace metric of a map, as a frozen record of plain numbers.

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
    WorkspaceMetrics
        A read-only mapping as well (``m["reachable_fraction"]``); ``to_dict()`` for JSON.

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
    instance_of("wmap", wmap, WorkspaceMap)
    check_grid(wmap.grid, "wmap", metrics=True)  # a map built from a grid made by hand may be larger
    # |det J| / rp^3 lies in [0, 1] (Hadamard): a threshold above 1 marks every node singular
    singular_tol = bounded("singular_tol", singular_tol, 0.0, 1.0)
    clear_angle = bounded("clear_angle", clear_angle, 0.0, math.pi, unit="rad")
    thread_count(workers)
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
    return WorkspaceMetrics(**out)
