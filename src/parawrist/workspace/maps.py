"""Workspace maps and metrics (paper §5): the feasible orientations connected to home.

The workspace (``CONVENTIONS.md``) is the set of feasible orientations (stroke,
joint angles, no collision) in the connected component of the home pose
``(0, 0, 0)``: poses in other components cannot be reached by moving.  It is
sampled on an Euler grid ``roll x pitch x yaw`` with one step on every axis,
symmetric about 0 so that home is a node.  Roll and yaw are periodic (a
component that leaves through +180 deg comes back through -180 deg); the
pitch axis stops at +-90 deg (the Euler-angle singularity, far outside any
wrist's reach).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .._core import feasibility as core
from .._core.layout import GEOMETRY_ROWS, LIMITS_SIZE
from .._validate import callable_or_none, duration_text, instance_of, integer, real_array, real_number, work_limit
from ..design import Design, as_design
from ..errors import UnreachableError
from ..tolerances import (
    MAP_BYTES_PER_NODE,
    MAX_MAP_NODES,
    MAX_POSE_CHECKS,
    MAX_WORKERS,
    METRICS_BYTES_PER_NODE,
    MIN_ANGLE_STEP,
    MIN_REFINE_TOL,
    POSE_SECONDS,
)
from .feasibility import limits_vector

__all__ = ["EulerGrid", "WorkspaceMap", "workspace_map", "angle_ranges", "ranges_many", "run_chunks", "thread_count",
           "grid_nodes", "walk_poses", "check_grid", "check_walks"]

#: Largest grid a map may hold (:data:`parawrist.tolerances.MAX_MAP_NODES`, with the reason).
MAX_NODES = MAX_MAP_NODES

#: SO(3) volume in ZYX Euler coordinates: int cos(pitch) d(roll) d(pitch) d(yaw) = 8 pi^2.
SO3_VOLUME = 8.0 * math.pi**2


def _axis(step: float, half: float, periodic: bool) -> np.ndarray:
    m = int(math.floor(half / step + 1e-9))
    v = step * np.arange(-m, m + 1)
    if periodic and abs(m * step - math.pi) < 1e-9:
        v = v[:-1]  # +pi is -pi
    return v


def grid_nodes(step: float, roll_max: float = math.pi, pitch_max: float = math.pi / 2,
               yaw_max: float = math.pi) -> float:
    """Nodes of the Euler grid of step ``step`` over the box ``+-roll_max x +-pitch_max x +-yaw_max`` (rad)
    (an upper bound: the count of :meth:`EulerGrid.make` to within one node per axis)."""
    return (2 * roll_max / step + 1) * (2 * pitch_max / step + 1) * (2 * yaw_max / step + 1)


def _finest_step(cap: float, roll_max: float, pitch_max: float, yaw_max: float) -> float:
    """The smallest step whose grid over the box has at most ``cap`` nodes, rad (bisection in log step)."""
    lo, hi = 1e-12, math.pi
    for _ in range(100):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if grid_nodes(mid, roll_max, pitch_max, yaw_max) > cap else (lo, mid)
    return hi


def map_step(step: Any, name: str = "step", *, roll_max: Any = math.pi, pitch_max: Any = math.pi / 2,
             yaw_max: Any = math.pi) -> float:
    """A map's grid step, rad, checked: in (0, 30 deg] and a grid of at most ``MAX_MAP_NODES`` nodes.

    ``ValueError`` naming ``name`` (or the box bound) otherwise; a grid too large says how many nodes,
    how much memory and time it would take and the finest step the box allows.
    """
    step = real_number(name, step)
    if not 0.0 < step <= math.radians(30):
        raise ValueError(f"{name}: must lie in (0, 30 deg], got {step!r} rad")
    box = []
    for bname, v, top in (("roll_max", roll_max, math.pi), ("pitch_max", pitch_max, math.pi / 2),
                          ("yaw_max", yaw_max, math.pi)):
        v = real_number(bname, v)
        if not 0.0 < v <= top + 1e-12:
            raise ValueError(f"{bname}: must lie in (0, {top:.6g}] rad, got {v!r}")
        box.append(v)
    nodes = grid_nodes(step, *box)
    if nodes > MAX_MAP_NODES:
        whole = all(v >= top - 1e-12 for v, top in zip(box, (math.pi, math.pi / 2, math.pi)))
        where = "the whole box" if whole else "the box +-{:.4g} x +-{:.4g} x +-{:.4g} deg".format(*map(math.degrees, box))
        finest = _finest_step(MAX_MAP_NODES, *box)
        work_limit(name, f"a {step:.3g} rad ({math.degrees(step):.3g} deg) grid of {where}", nodes, MAX_MAP_NODES,
                   unit="nodes", nbytes=nodes * MAP_BYTES_PER_NODE,
                   hint=f"{name} >= {finest:.3g} rad ({math.degrees(finest):.3g} deg) on it, or a smaller box")
    return step


def check_grid(grid: EulerGrid, name: str = "grid", *, metrics: bool = False) -> None:
    """Refuse a grid of more than ``MAX_MAP_NODES`` nodes (one built directly, not by :meth:`EulerGrid.make`)."""
    nodes = float(grid.roll.size) * grid.pitch.size * grid.yaw.size
    work_limit(name, f"a grid of {grid.roll.size} x {grid.pitch.size} x {grid.yaw.size}", nodes, MAX_MAP_NODES,
               unit="nodes", nbytes=nodes * (METRICS_BYTES_PER_NODE if metrics else MAP_BYTES_PER_NODE),
               hint="a coarser step or a smaller box")


def walk_poses(step: float, refine_tol: float = 0.0,
               limits: Sequence[float] = (math.pi, math.pi / 2, math.pi)) -> float:
    """Most poses the D-range walks of one design check (Eq. 3: each angle both ways to its limit).

    ``2 sum(limits) / step`` steps, and with refinement ~``log2(step / refine_tol)`` bisection steps
    for each of the six limits.  A walk stops at the first infeasible pose, so this bounds the work.
    """
    n = 2.0 * float(sum(limits)) / step + 6.0
    if refine_tol > 0.0:
        n += 6.0 * max(1.0, math.ceil(math.log2(max(step / refine_tol, 1.0))) + 1.0)
    return n


def check_walks(count: float, step: float, refine_tol: float, *, name: str = "designs", extra: float = 0.0,
                what: str = "", limits: Sequence[float] = (math.pi, math.pi / 2, math.pi)) -> None:
    """Refuse ``count`` evaluations of (D-range walks + ``extra`` poses each) beyond ``MAX_POSE_CHECKS`` poses."""
    per = walk_poses(step, refine_tol, limits) + extra
    total = float(count) * per
    if total > MAX_POSE_CHECKS:
        what = what or f"{count:.0f} D-range walks at step {step:.3g} rad"
        work_limit(name, f"{what}, {per:.3g} poses each,", total, MAX_POSE_CHECKS,
                   hint=f"at most {max(0, int(MAX_POSE_CHECKS // per)):,} such evaluations a call")


@dataclass(frozen=True)
class EulerGrid:
    """A regular Euler-angle grid, symmetric about home.

    Attributes
    ----------
    step : float, rad
    roll, pitch, yaw : ndarray, rad
        Node values on each axis (roll and yaw within [-pi, pi), pitch within [-pi/2, pi/2]).
    """

    step: float
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray

    @classmethod
    def make(cls, step: float, *, roll_max: float = math.pi, pitch_max: float = math.pi / 2,
             yaw_max: float = math.pi) -> EulerGrid:
        """Grid over ``[-roll_max, roll_max] x [-pitch_max, pitch_max] x [-yaw_max, yaw_max]`` (rad)."""
        step = map_step(step, roll_max=roll_max, pitch_max=pitch_max, yaw_max=yaw_max)
        return cls(float(step), _axis(step, roll_max, roll_max >= math.pi - 1e-12),
                   _axis(step, pitch_max, False), _axis(step, yaw_max, yaw_max >= math.pi - 1e-12))

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.roll.size, self.pitch.size, self.yaw.size)

    @property
    def periodic(self) -> tuple[bool, bool]:
        """Whether the roll and the yaw axes wrap around (they span the full circle)."""
        return (self.roll.size * self.step > 2 * math.pi - 1e-9, self.yaw.size * self.step > 2 * math.pi - 1e-9)

    @property
    def home_index(self) -> tuple[int, int, int]:
        return (int(np.argmin(np.abs(self.roll))), int(np.argmin(np.abs(self.pitch))), int(np.argmin(np.abs(self.yaw))))

    def points(self, mask: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
        """Node angles ``(n, 3)`` rad, all nodes or those where ``mask`` (shape :attr:`shape`) is True."""
        idx = np.argwhere(mask) if mask is not None else np.indices(self.shape).reshape(3, -1).T
        return np.column_stack([self.roll[idx[:, 0]], self.pitch[idx[:, 1]], self.yaw[idx[:, 2]]])


@dataclass(frozen=True)
class WorkspaceMap:
    """The sampled workspace of one design.

    Attributes
    ----------
    design : Design
    grid : EulerGrid
    feasible : ndarray bool, shape grid.shape
        Every feasible node (all components).
    reachable : ndarray bool, shape grid.shape
        The feasible nodes connected to home (the workspace).
    """

    design: Design
    grid: EulerGrid
    feasible: np.ndarray
    reachable: np.ndarray
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def reachable_fraction(self) -> float:
        """Fraction of the grid's roll x pitch x yaw box that is in the workspace."""
        return float(self.reachable.mean())

    @property
    def haar_fraction(self) -> float:
        """Volume of the workspace by the Haar (uniform) measure of SO(3), as a fraction of SO(3).

        Each node stands for ``cos(pitch) step^3`` of the 8 pi^2 total.
        """
        w = np.cos(self.grid.pitch)[None, :, None]
        return float(np.sum(self.reachable * w) * self.grid.step**3 / SO3_VOLUME)

    def pointing_mask(self) -> NDArray[np.bool_]:
        """(pitch, yaw) nodes whose barrel direction ``u = R e_x`` is reached with some roll.

        The barrel direction depends on pitch and yaw only
        (``u = (cos yaw cos pitch, sin yaw cos pitch, -sin pitch)``), so the
        pointing workspace is the workspace projected along roll.
        """
        return np.asarray(self.reachable.any(axis=0))

    @property
    def pointing_coverage(self) -> float:
        """Solid angle of the reachable barrel directions, sr (4 pi = every direction)."""
        w = np.cos(self.grid.pitch)[:, None]
        return float(np.sum(self.pointing_mask() * w) * self.grid.step**2)

    def ranges(self) -> dict[str, tuple[float, float]]:
        """(min, max) of each angle over the workspace, rad (not the D ranges of Eq. 3)."""
        pts = self.grid.points(self.reachable)
        return {k: (float(pts[:, i].min()), float(pts[:, i].max())) for i, k in enumerate(("roll", "pitch", "yaw"))}


Progress = Callable[[int, int], Any]


def thread_count(workers: int | None) -> int:
    """``workers`` threads, default every core; ``ValueError`` below 1."""
    if workers is None:
        return os.cpu_count() or 1
    return integer("workers", workers, 1, MAX_WORKERS)


def run_chunks(n: int, work: Callable[[int, int], None], *, workers: int, per_worker: int = 8,
               progress: Progress | None = None) -> None:
    """Split ``range(n)`` into contiguous chunks and call ``work(lo, hi)`` on each.

    The compiled kernels release the GIL, so with ``workers > 1`` the chunks run on a
    thread pool and use every core; ``per_worker`` chunks per thread balance the load;
    ``progress(done, total)`` is called after each chunk.
    """
    nchunk = max(1, min(n, per_worker * workers))
    bounds = np.linspace(0, n, nchunk + 1).astype(int)
    done = [0]

    def one(c):
        work(int(bounds[c]), int(bounds[c + 1]))
        done[0] += 1
        if progress is not None:
            progress(done[0], nchunk)

    if workers == 1:
        for c in range(nchunk):
            one(c)
    else:
        with ThreadPoolExecutor(max_workers=workers) as ex:
            list(ex.map(one, range(nchunk)))


def _evaluate_grid(design: Design, grid: EulerGrid, workers: int, progress: Progress | None) -> np.ndarray:
    ok = np.zeros(grid.shape, dtype=np.bool_)
    geom, lims = design.packed_geometry, limits_vector(design)

    def work(lo: int, hi: int) -> None:  # a block of roll slices
        out = np.zeros((hi - lo, grid.pitch.size, grid.yaw.size), dtype=np.bool_)
        core.grid_ok(np.ascontiguousarray(grid.roll[lo:hi]), grid.pitch, grid.yaw, geom, lims, out)
        ok[lo:hi] = out

    run_chunks(grid.roll.size, work, workers=workers, progress=progress)
    return ok


def _home_component(ok: np.ndarray, grid: EulerGrid) -> np.ndarray:
    """Feasible nodes 6-connected to home, with roll and yaw wrapping where the grid spans 2 pi."""
    labels, n = ndimage.label(ok)  # face connectivity
    if n == 0:
        return np.zeros_like(ok)
    # Union-find of labels that touch across a periodic seam.
    parent = np.arange(n + 1)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    wrap_r, wrap_y = grid.periodic
    seams = []
    if wrap_r:
        seams.append((labels[0], labels[-1]))
    if wrap_y:
        seams.append((labels[:, :, 0], labels[:, :, -1]))
    for A, B in seams:
        both = (A > 0) & (B > 0)
        for x, y in set(zip(A[both].tolist(), B[both].tolist())):
            rx, ry = find(x), find(y)
            if rx != ry:
                parent[max(rx, ry)] = min(rx, ry)
    hl = labels[grid.home_index]
    if hl == 0:
        return np.zeros_like(ok)
    root = find(hl)
    roots = np.array([find(i) for i in range(n + 1)])
    return roots[labels] == root


def workspace_map(design: Design, step: float = math.radians(2.0), *, grid: EulerGrid | None = None,
                  workers: int | None = None, progress: Progress | None = None) -> WorkspaceMap:
    """Sample the workspace of a design on an Euler grid.

    Parameters
    ----------
    design : Design
    step : float, rad
        Grid step on every axis (ignored when ``grid`` is given).  A 1 deg grid
        of the whole box is 360 x 181 x 360 = 23.5 million poses; a grid may have at most
        ``MAX_MAP_NODES`` (1e8: ~14 bytes a node, ~1 us a node on one core), so the whole box
        takes steps of at least 0.0108 rad (0.617 deg).
    grid : EulerGrid, optional
        A custom grid (e.g. a smaller box).
    workers : int, optional
        Threads (the compiled kernel releases the GIL); default: every core.
    progress : callable(done, total), optional
        Called after each chunk of roll slices.

    Returns
    -------
    WorkspaceMap

    Raises
    ------
    UnreachableError
        If the home pose itself is infeasible (the workspace is empty).
    """
    as_design(design)
    if grid is None:
        grid = EulerGrid.make(step)
    else:
        check_grid(instance_of("grid", grid, EulerGrid))
    workers = thread_count(workers)
    callable_or_none("progress", progress)
    ok = _evaluate_grid(design, grid, workers, progress)
    if not ok[grid.home_index]:
        raise UnreachableError(f"design {design.name!r}: the home pose violates a condition; the workspace is empty")
    return WorkspaceMap(design, grid, ok, _home_component(ok, grid))


def ranges_many(designs: Iterable[Design], *, step: float = math.radians(1.0), refine_tol: float = 1e-6,
                limits: Sequence[float] = (math.pi, math.pi / 2, math.pi)) -> NDArray[np.float64]:
    """D ranges of Eq. 3 for many designs at once (compiled; the GA's inner loop).

    Parameters
    ----------
    designs : sequence of Design
    step : float, rad
        Walking step from home.
    refine_tol : float, rad
        Bisection tolerance on each limit (0: the step-quantised limit).
    limits : (3,) rad
        Largest |angle| walked on each axis.

    Returns
    -------
    lim : ndarray, shape (M, 3, 2), rad
        Lower and upper limit of roll, pitch, yaw; ``D = lim[..., 1] - lim[..., 0]``
        (0 where home is infeasible).
    """
    step, refine_tol = walk_options(step, refine_tol)
    lim3 = _walk_limits(limits)
    if isinstance(designs, Design) or designs is None or isinstance(designs, (str, bytes)):
        raise TypeError(f"designs: expected a sequence of parawrist.Design, got {type(designs).__name__}")
    try:
        designs = list(designs)
    except TypeError as exc:
        raise TypeError(f"designs: expected a sequence of parawrist.Design, got {type(designs).__name__}") from exc
    for d in designs:
        as_design(d, "designs")
    check_walks(len(designs), step, refine_tol, name="designs, step", limits=lim3.tolist())
    geoms = np.stack([d.packed_geometry for d in designs]) if designs else np.zeros((0, GEOMETRY_ROWS, 3))
    lims = np.stack([limits_vector(d) for d in designs]) if designs else np.zeros((0, LIMITS_SIZE))
    out = np.zeros((len(designs), 3, 2))
    core.ranges_batch(geoms, lims, float(step), lim3, float(refine_tol), out)
    return out


def walk_options(step: Any, refine_tol: Any) -> tuple[float, float]:
    """The step and bisection tolerance of a D-range walk, checked so that the walk ends.

    ``step`` in ``[MIN_ANGLE_STEP, pi]`` rad (a smaller step walks millions of poses per axis);
    ``refine_tol`` 0 (no refinement) or in ``[MIN_REFINE_TOL, pi]`` rad (a smaller tolerance is below
    the spacing of float64 angles, and the bisection never ends).  Else ``ValueError`` naming it.
    """
    step = real_number("step", step)
    if not MIN_ANGLE_STEP <= step <= math.pi:
        why = (f" (a walk at {step:.3g} rad would check up to {walk_poses(step):.3g} poses a design, "
               f"~{duration_text(walk_poses(step) * POSE_SECONDS)} on one core)" if 0.0 < step < MIN_ANGLE_STEP else "")
        raise ValueError(f"step: must lie in [{MIN_ANGLE_STEP:g}, {math.pi:g}] rad{why}, got {step:g}")
    refine_tol = real_number("refine_tol", refine_tol, nonnegative=True)
    if refine_tol != 0.0 and not MIN_REFINE_TOL <= refine_tol <= math.pi:
        why = (" (below the float64 spacing of angles near pi the bisection never ends)"
               if refine_tol < MIN_REFINE_TOL else "")
        raise ValueError(f"refine_tol: must lie in [{MIN_REFINE_TOL:g}, {math.pi:g}] rad or be 0 (no refinement)"
                         f"{why}, got {refine_tol:g}")
    return step, refine_tol


def _walk_limits(limits: Any) -> NDArray[np.float64]:
    """Largest |roll|, |pitch|, |yaw| walked: three angles in (0, pi], (0, pi/2], (0, pi] rad."""
    if isinstance(limits, (tuple, list)) and any(isinstance(v, (bool, np.bool_)) for v in limits):
        raise ValueError(f"limits: expected three angles in rad, got {limits!r}")
    arr = real_array("limits", limits)
    if arr.shape != (3,):
        raise ValueError(f"limits: expected three angles (roll, pitch, yaw) in rad, got shape {arr.shape}")
    for v, top, k in zip(arr, (math.pi, math.pi / 2, math.pi), ("roll", "pitch", "yaw")):
        if not 0.0 < v <= top + 1e-12:
            raise ValueError(f"limits: the {k} limit must lie in (0, {top:.6g}] rad, got {v!r}")
    return np.ascontiguousarray(arr)


def angle_ranges(design: Design, *, step: float = math.radians(1.0), refine_tol: float = 1e-6) -> dict[str, Any]:
    """The ranges ``D_roll, D_pitch, D_yaw`` of Eq. 3 for one design.

    Each angle is moved from home with the other two held at zero, in both
    directions, until a condition of §5 fails (the paper varies the angles one
    at a time).

    Returns
    -------
    dict
        ``{"roll": (lo, hi), "pitch": ..., "yaw": ..., "D": (D_roll, D_pitch, D_yaw)}``, rad.
    """
    as_design(design)
    lim = ranges_many([design], step=step, refine_tol=refine_tol)[0]
    out: dict[str, Any] = {k: (float(lim[i, 0]), float(lim[i, 1])) for i, k in enumerate(("roll", "pitch", "yaw"))}
    out["D"] = tuple(float(lim[i, 1] - lim[i, 0]) for i in range(3))
    return out
