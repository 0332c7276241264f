"""Reachability of a line of sight with any roll, and the nearest feasible orientation.

The safe set (``../shared/CONVENTIONS.md``, "Reachability and the safe set") is the set of
orientations ``q`` with ``feasible(design, q).ok`` when every leg keeps a stroke margin (2 mm by
default) at both ends.  A line of sight ``los`` is *reachable* when some orientation of the safe set
points the barrel (the platform ``u`` axis, ``R[:, 0]``) exactly along it, with any roll.

Method.  ``R e_x`` does not depend on roll in the ZYX convention, so the rotations pointing along
``los`` are exactly ``R_los Rx(phi)`` with ``R_los = Rz(yaw) Ry(pitch)``, i.e. the Euler angles
``(phi, pitch, yaw)`` with ``pitch = atan2(-los_z, |los_xy|)``, ``yaw = atan2(los_y, los_x)``
(0 on the vertical) and the roll ``phi`` free.  A compiled kernel (:mod:`parawrist._core.reach`)
walks the roll circle outwards from a preferred roll at ``roll_step`` (1 deg).  Each squared leg
length is a sinusoid of the roll, so the stroke-feasible arcs are known exactly: a direction with
none is refused without a full check; otherwise the full check of ``pw.feasible`` runs at the grid
rolls where the stroke passes and the walk stops at the first feasible one.  Arcs narrower than the
step are caught by the midpoint of every exact stroke arc (stroke-limited) and by a 1/16-step scan
around the roll of least tube overlap (collision-limited).  A reported orientation is always
accepted by the same check as ``pw.feasible``; a feasible arc narrower than ~1/16 deg can still be
missed (such a line of sight lies within ~0.01 deg of the reach boundary).

Nearest feasible orientation, for an unreachable line of sight: the feasible orientation (any
roll) whose barrel is nearest it, i.e. the minimum over the safe set of the pointing error.  Rings
of directions at ``k search_step`` (k = 1, 2, ...) around ``los``, spaced about ``search_step``
along the ring, are scanned until one holds a reachable direction; along each reachable azimuth the
reach boundary is bisected between the two rings (to ~4e-6 rad), and a golden-section search over
the azimuth refines the minimum.  The reported error is that of a verified feasible orientation, so
it is never below the true minimum; in tests/test_reach.py it is never above a brute-force minimum
(a 2 deg Euler grid refined at 0.1 deg) by more than 0.1 deg (usually below it, by up to 1 deg),
and no random feasible orientation near the answer improves on it by 0.1 deg.  A feature of the reachable set narrower than the ring spacing can be missed
(the search then returns a farther local minimum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._core import reach as core
from .._core.layout import pack_limits
from .._validate import as_vectors, bounded, flag, freeze, integer, real_array, work_limit
from ..design import Design, as_design
from ..tolerances import (
    MAX_ANGLE,
    MAX_ANGLE_STEP,
    MAX_SIM_STEPS,
    REACH_GLOBAL_EVERY,
    REACH_MARGIN,
    REACH_MIN_SEARCH_STEP,
    REACH_MIN_STEP,
    REACH_REFINE_EVERY,
    REACH_ROLL_STEP,
    REACH_SEARCH_STEP,
)
from .maps import run_chunks, thread_count

__all__ = ["Reach", "ReachTrack", "reachable", "nearest_feasible", "reach_track", "unit_lines_of_sight",
           "margin_limits"]


@dataclass(frozen=True)
class Reach:
    """Reachability of lines of sight (read-only arrays).

    Attributes
    ----------
    ok : ndarray (...,) bool
        Some orientation of the safe set points the barrel exactly along the line of sight.
    q : ndarray (..., 3), rad
        ``[roll, pitch, yaw]``.  Where ``ok``: a feasible orientation pointing along the line of
        sight, with the feasible roll (on the scan's grid) nearest the preferred ``roll``.  Where
        not: with ``nearest``, the feasible orientation nearest the line of sight (see ``error``);
        without, the orientation along the line of sight at the preferred roll (infeasible).
    error : ndarray (...,), rad
        Pointing error of ``q``: 0 where ``ok``; the nearest-feasible pointing error where not
        (with ``nearest``), ``pi`` (not searched) without it, or if no feasible orientation was found.
    margin : float, m
        The stroke margin used.
    """

    ok: np.ndarray
    q: np.ndarray
    error: np.ndarray
    margin: float


def unit_lines_of_sight(los: ArrayLike, name: str = "los") -> np.ndarray:
    """``los`` (..., 3) as finite unit vectors (scaled first, so huge or tiny vectors normalise exactly).

    ``ValueError`` naming ``name`` for a wrong shape, a non-finite value or a zero vector.
    """
    v = as_vectors(los, name)
    big = np.max(np.abs(v), axis=-1)
    if np.any(big == 0.0):
        bad = np.argwhere(big == 0.0)[0]
        raise ValueError(f"{name}: a line of sight must be a nonzero vector; zero at index {tuple(int(i) for i in bad)}")
    v = v / big[..., None]
    return v / np.linalg.norm(v, axis=-1)[..., None]


def margin_limits(design: Design, margin: Any) -> tuple[float, np.ndarray]:
    """The validated ``margin`` (m) and the compiled feasibility limits of the safe set (stroke shrunk by it)."""
    lo, hi = design.stroke
    half = 0.5 * (hi - lo)
    m = bounded("margin", margin, 0.0, half, unit="m")
    if m >= half:
        raise ValueError(f"margin: must be below half the stroke ({half:g} m), got {m:g} m")
    lims = pack_limits((lo + m, hi - m), design.beta, design.cylinder_length, design.piston_length,
                       design.cylinder_outer_radius, design.piston_outer_radius, design.mast_radius)
    return m, lims


def reachable(design: Design, los: ArrayLike, *, margin: float = REACH_MARGIN, roll: ArrayLike = 0.0,
              nearest: bool = False, roll_step: float = REACH_ROLL_STEP,
              search_step: float = REACH_SEARCH_STEP, workers: int | None = 1) -> Reach:
    """Whether a feasible orientation (any roll) points the barrel along each line of sight.

    Parameters
    ----------
    design : Design
    los : array_like (..., 3)
        Lines of sight in the base frame (any nonzero vectors; only the direction counts).
    margin : float, m
        Stroke margin at both ends (the conventions' 2 mm); in ``[0, half the stroke)``.
    roll : float or array_like (...), rad
        Preferred roll: the reported roll of a reachable line of sight is the feasible one nearest
        it (the current roll keeps an aim continuous).  ``|roll| <= 1e3``.
    nearest : bool
        Also find, for each unreachable line of sight, the nearest feasible orientation
        (:func:`nearest_feasible`); costs a search per unreachable one (~ms).
    roll_step, search_step : float, rad
        Roll scan step (in ``[0.01 deg, 1 rad]``) and ring spacing of the nearest search (in
        ``[0.1 deg, 1 rad]``); the defaults are 1 deg.
    workers : int or None
        Threads over the batch (None: every core).

    Returns
    -------
    Reach
    """
    as_design(design)
    u = unit_lines_of_sight(los)
    m, lims = margin_limits(design, margin)
    rstep = bounded("roll_step", roll_step, REACH_MIN_STEP, MAX_ANGLE_STEP, unit="rad")
    sstep = bounded("search_step", search_step, REACH_MIN_SEARCH_STEP, MAX_ANGLE_STEP, unit="rad")
    near = flag("nearest", nearest)
    w = thread_count(workers)
    r = real_array("roll", roll)
    if not np.all(np.isfinite(r)) or np.any(np.abs(r) > MAX_ANGLE):
        raise ValueError(f"roll: must be finite angles with |roll| <= {MAX_ANGLE:g} rad")
    shp = u.shape[:-1]
    try:
        r = np.broadcast_to(r, shp)
    except ValueError:
        raise ValueError(f"roll: shape {r.shape} does not broadcast to the lines of sight' shape {shp}") from None
    uf = np.ascontiguousarray(u.reshape(-1, 3))
    rf = np.ascontiguousarray(r.reshape(-1), dtype=np.float64)
    n = uf.shape[0]
    nroll = max(3, int(math.ceil(2.0 * math.pi / rstep - 1e-9)))
    ok = np.zeros(n, dtype=np.bool_)
    q = np.zeros((n, 3))
    err = np.zeros(n)
    geom = design.packed_geometry

    def work(lo: int, hi: int) -> None:
        core.reach_batch(uf[lo:hi], rf[lo:hi], nroll, sstep, near, geom, lims, ok[lo:hi], q[lo:hi], err[lo:hi])

    if n:
        run_chunks(n, work, workers=w, per_worker=4 if w > 1 else 1)
    ok_s, q_s, err_s = ok.reshape(shp), q.reshape(*shp, 3), err.reshape(shp)
    freeze(ok_s, q_s, err_s)
    return Reach(ok=ok_s, q=q_s, error=err_s, margin=m)


def nearest_feasible(design: Design, los: ArrayLike, *, margin: float = REACH_MARGIN, roll: ArrayLike = 0.0,
                     roll_step: float = REACH_ROLL_STEP, search_step: float = REACH_SEARCH_STEP,
                     workers: int | None = 1) -> Reach:
    """The feasible orientation (any roll) whose barrel is nearest each line of sight, and its error.

    :func:`reachable` with ``nearest=True``: ``error`` (rad) is 0 for a reachable line of sight and
    the smallest pointing error over the safe set otherwise (what the aim holds while the target is
    out of reach); ``q`` the orientation achieving it.  Accuracy: module docstring.
    """
    return reachable(design, los, margin=margin, roll=roll, nearest=True, roll_step=roll_step,
                     search_step=search_step, workers=workers)


@dataclass(frozen=True)
class ReachTrack:
    """The safe aim along a sequence of lines of sight (:func:`reach_track`; read-only arrays).

    Attributes
    ----------
    ok : ndarray (n,) bool
        The line of sight is reachable (some feasible orientation, any roll, points along it).
    q : ndarray (n, 3), rad
        A feasible orientation: along the line of sight where ``ok`` (the feasible roll nearest the
        preferred one, moved to the edge of its arc), the nearest feasible one elsewhere.
    error : ndarray (n,), rad
        Pointing error of ``q`` (0 where ``ok``; the nearest-feasible distance elsewhere, ``pi`` only
        where nothing feasible was found).
    jump : ndarray (n,) bool
        The nearest feasible orientation jumped to another part of the reach boundary at this
        sample (found by the periodic cold search; e.g. a target passing directly behind the mount).
    margin : float, m
    """

    ok: np.ndarray
    q: np.ndarray
    error: np.ndarray
    jump: np.ndarray
    margin: float


def barrel_angles(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(pitch, yaw)`` (rad) of the barrel pointing along unit vectors ``u`` (..., 3) (yaw 0 on the vertical)."""
    h = np.hypot(u[..., 0], u[..., 1])
    return np.arctan2(-u[..., 2], h), np.where(h > 0.0, np.arctan2(u[..., 1], u[..., 0]), 0.0)


def reach_track(design: Design, los: ArrayLike, *, margin: float = REACH_MARGIN, roll: ArrayLike = 0.0,
                refine_every: int = REACH_REFINE_EVERY, global_every: int = REACH_GLOBAL_EVERY,
                roll_step: float = REACH_ROLL_STEP, search_step: float = REACH_SEARCH_STEP,
                angles: ArrayLike | None = None, roll_slew: float = 0.0) -> ReachTrack:
    """Reachability and the nearest feasible orientation along a sequence of lines of sight (warm-started).

    For a time series (a target's lines of sight sampled at a control rate) :func:`nearest_feasible`
    per sample costs ~0.4-2 ms; here each sample continues from the previous one: a reachable line of
    sight costs one feasibility check when the preferred roll is feasible; out of reach, the nearest
    feasible orientation is found cold at the first sample, then followed along the boundary by a
    bracketed bisection along the azimuth of the previous boundary point (~10 checks a sample),
    refined over the azimuth every ``refine_every`` samples and compared with a cold search every
    ``global_every`` samples (it switches when another part of the boundary became nearer by more
    than 1e-4 rad; ``jump`` flags the switch).  Accuracy as :func:`nearest_feasible` plus
    ``BOUNDARY_INSET`` (1e-4 rad: the warm point is taken that far into the reach, where its arc of
    feasible rolls has a width, with its roll in that arc, so that it moves continuously), to the
    bisection's 4e-6 rad along the azimuth found.

    Parameters
    ----------
    design : Design
    los : array_like (n, 3)
        Lines of sight in the base frame, in time order (nonzero vectors); at most ``MAX_SIM_STEPS`` (1e8).
    margin : float, m
        Stroke margin at both ends (``[0, half the stroke)``).
    roll : float or array_like (n,), rad
        Preferred roll per sample (``|roll| <= 1e3``): a reachable line of sight takes it when it is
        feasible, else the nearest feasible roll (the edge of the arc facing it).
    refine_every, global_every : int
        Samples between the azimuth refinements and between the cold checks (>= 1).
    roll_step, search_step : float, rad
        As in :func:`reachable`.
    angles : array_like (n, 2) or None, rad
        ``[pitch, yaw]`` of the barrel along each line of sight, if already known (taken as given, so
        an aim computed elsewhere is kept bit for bit); default: from ``los``.
    roll_slew : float, rad
        Where the preferred roll differs from the previous sample's roll by more than this, the
        preference is taken that far from it instead (the roll returns to the preference gradually,
        e.g. from the boundary's roll after the target comes back into reach); 0: no limit.

    Returns
    -------
    ReachTrack
    """
    as_design(design)
    if isinstance(los, np.ndarray) and los.ndim == 2:  # refuse a runaway before reading the series
        work_limit("los", "a track of this many samples", los.shape[0], MAX_SIM_STEPS, unit="samples")
    u = unit_lines_of_sight(los)
    if u.ndim != 2:
        raise ValueError(f"los: expected (n, 3) lines of sight in time order, got shape {u.shape}")
    n = u.shape[0]
    work_limit("los", "a track of this many samples", n, MAX_SIM_STEPS, unit="samples")  # as the longest run
    m, lims = margin_limits(design, margin)
    rstep = bounded("roll_step", roll_step, REACH_MIN_STEP, MAX_ANGLE_STEP, unit="rad")
    sstep = bounded("search_step", search_step, REACH_MIN_SEARCH_STEP, MAX_ANGLE_STEP, unit="rad")
    slew = bounded("roll_slew", roll_slew, 0.0, MAX_ANGLE_STEP, unit="rad")
    ref_every = integer("refine_every", refine_every, 1, MAX_SIM_STEPS)
    glob_every = integer("global_every", global_every, 1, MAX_SIM_STEPS)
    r = real_array("roll", roll)
    if not np.all(np.isfinite(r)) or np.any(np.abs(r) > MAX_ANGLE):
        raise ValueError(f"roll: must be finite angles with |roll| <= {MAX_ANGLE:g} rad")
    try:
        r = np.ascontiguousarray(np.broadcast_to(r, (n,)), dtype=np.float64)
    except ValueError:
        raise ValueError(f"roll: shape {r.shape} does not broadcast to ({n},) samples") from None
    if angles is None:
        pitch, yaw = barrel_angles(u)
    else:
        a = real_array("angles", angles)
        if a.shape != (n, 2) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > MAX_ANGLE):
            raise ValueError(f"angles: expected ({n}, 2) finite [pitch, yaw] in rad, got shape {a.shape}")
        pitch, yaw = a[:, 0], a[:, 1]
    pitch = np.ascontiguousarray(pitch, dtype=np.float64)
    yaw = np.ascontiguousarray(yaw, dtype=np.float64)
    nroll = max(3, int(math.ceil(2.0 * math.pi / rstep - 1e-9)))
    ok = np.zeros(n, dtype=np.bool_)
    q = np.zeros((n, 3))
    err = np.zeros(n)
    jump = np.zeros(n, dtype=np.bool_)
    if n:
        core.aim_track(np.ascontiguousarray(u), pitch, yaw, r, slew, nroll, sstep, ref_every, glob_every,
                       design.packed_geometry, lims, ok, q, err, jump)
    freeze(ok, q, err, jump)
    return ReachTrack(ok=ok, q=q, error=err, jump=jump, margin=m)
