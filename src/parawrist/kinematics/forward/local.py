"""Local forward kinematics (paper §4.2): Newton-Raphson on SO(3) from a guess.

The paper writes Eq. 2 three times and solves the nonlinear system by
Newton-Raphson from the ANN's estimate.  Here the unknown is the rotation
itself, updated on the group (``R <- cay(dphi) R``) with the angular Jacobian of
Eq. 5 as the derivative, so there is no gimbal lock in the solve and the
convergence is quadratic.  Near a singularity the step is damped
(Levenberg-Marquardt); if the solve still fails the nearest of all assembly
modes is taken (:mod:`.polynomial`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._core import newton
from ..._validate import as_angles, as_legs, vec3_or_none, work_limit
from ...design import Design, as_design
from ...errors import NoAssemblyError
from ...rotations import rotation_angle, rotation_unchecked
from ...tolerances import MAX_SIM_STEPS, TRACK_REACH, TRACK_REACH_FLOOR
from .polynomial import fk_all_batch
from .result import FKResult, NewtonOptions

__all__ = ["fk", "fk_track"]

_DEFAULT = NewtonOptions()


def _single_pose(legs: Any, guess: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(legs, guess)`` as two float64 (3,) arrays if they are one pose, else None.

    One pose is what a tracking loop passes once per sample; anything else (batches,
    bad input) takes the checked, batched path, which also raises the errors.
    """
    if type(legs) is not np.ndarray or legs.dtype is not _F64:
        legs = np.asarray(legs, dtype=np.float64) if _plain(legs) else None
    if guess is None:
        guess = _HOME
    elif type(guess) is not np.ndarray or guess.dtype is not _F64:
        guess = np.asarray(guess, dtype=np.float64) if _plain(guess) else None
    if legs is None or guess is None or legs.shape != _S3 or guess.shape != _S3:
        return None
    return legs, guess


_HOME = np.zeros(3)
_HOME.setflags(write=False)
_ND = np.ndarray
_F64 = np.dtype(np.float64)
_S3 = (3,)
_single = FKResult._single


def _plain(x: Any) -> bool:
    """A flat list/tuple of three real numbers, not bools (anything else takes the checked path)."""
    return (isinstance(x, (list, tuple)) and len(x) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x))


def fk(design: Design, legs: ArrayLike, guess: ArrayLike | None = None, *,
       options: NewtonOptions = _DEFAULT) -> FKResult:
    """Orientation of the platform for the given leg lengths, near a guess.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (..., 3), m
        Leg lengths.
    guess : array_like, shape (..., 3), rad, optional
        Starting orientation ``[roll, pitch, yaw]`` (the previous pose when
        tracking); broadcast against ``legs``.  Default: home, ``(0, 0, 0)``.
    options : NewtonOptions

    Returns
    -------
    FKResult
        ``q`` has the broadcast shape of ``legs`` and ``guess``.

    Raises
    ------
    TypeError
        ``design`` not a :class:`~parawrist.Design`, ``options`` not a :class:`NewtonOptions`.
    ValueError
        Non-finite, non-positive or wrongly shaped input.
    NoAssemblyError
        Some leg set has no real assembly (the fallback found no mode).
    """
    # One pose: one compiled call.  The kernel checks the numbers (and the guess bound
    # MAX_GUESS) only to decide whether it may answer; any failure falls through to the
    # checked path below, which raises the errors.  The common case of a loop (float64 (3,)
    # arrays, a Design and NewtonOptions) is tested inline by exact types first, before
    # anything else (~0.2 us less than the general gate in the else branch).
    if (type(legs) is _ND and type(guess) is _ND and legs.dtype is _F64 and guess.dtype is _F64
            and legs.shape == _S3 and guess.shape == _S3 and type(design) is Design
            and type(options) is NewtonOptions):
        q = np.empty(3)
        status, it, res = newton.fk_one_checked(legs, guess, design.packed_geometry, options.packed, q)
        if status == 0:
            return _single(q, it, res)
    else:
        if type(design) is not Design:
            design = as_design(design)
        if type(options) is not NewtonOptions:
            options = _check_options(options)
        x = vec3_or_none(legs)
        g = _HOME if guess is None else vec3_or_none(guess)
        if x is None or g is None:
            pose = _single_pose(legs, guess)
            if pose is not None:
                x, g = pose
        if x is not None and g is not None:
            q = np.empty(3)
            status, it, res = newton.fk_one_checked(x, g, design.packed_geometry, options.packed, q)
            if status == 0:
                return _single(q, it, res)
    legs = as_legs(legs)
    guess = np.zeros(3) if guess is None else as_angles(guess, "guess")  # MAX_GUESS = MAX_POSE_ANGLE
    legs, guess = np.broadcast_arrays(legs, guess)
    shape = legs.shape
    L = np.ascontiguousarray(legs.reshape(-1, 3))
    G = np.ascontiguousarray(guess.reshape(-1, 3))
    n = L.shape[0]
    q = np.empty((n, 3))
    conv = np.empty(n, dtype=np.bool_)
    iters = np.empty(n, dtype=np.int64)
    resid = np.empty(n)
    o = options
    newton.fk_batch(L, G, design.packed_geometry, o.packed, q, conv, iters, resid)
    fallback = np.zeros(n, dtype=np.bool_)
    failed = np.flatnonzero(~conv)
    if failed.size and o.fallback:
        modes = fk_all_batch(design, L[failed], options=o)
        none = failed[modes.count == 0]
        if none.size:
            k = int(none[0])
            raise NoAssemblyError(
                f"legs {L[k].tolist()} m (batch index {k}"
                + (f", and {none.size - 1} more" if none.size > 1 else "")
                + ") have no real assembly: no orientation of the platform gives these lengths"
            )
        Rg = rotation_unchecked(G[failed])[:, None]
        Rm = rotation_unchecked(modes.q)
        ang = np.where(modes.valid, rotation_angle(Rg, Rm), np.inf)
        best = np.argmin(ang, axis=1)
        idx = np.arange(failed.size)
        qm = modes.q[idx, best]
        two_pi = 2.0 * np.pi
        for j in (0, 2):  # unwrap towards the guess, as the local solver does
            qm[:, j] += two_pi * np.round((G[failed, j] - qm[:, j]) / two_pi)
        q[failed] = qm
        resid[failed] = modes.residual[idx, best]
        conv[failed] = resid[failed] <= o.tol
        fallback[failed] = True
    if conv.all():
        reason = "converged" + (f" ({int(fallback.sum())} by the all-modes fallback)" if fallback.any() else "")
    else:
        reason = f"{int((~conv).sum())} of {n} solves did not converge (max residual {resid.max():.3g} m)"
    if len(shape) == 1:  # one pose: NumPy scalars, as the compiled single-pose path gives
        return FKResult(q=q[0], converged=conv[0], iterations=iters[0], residual=resid[0], fallback=fallback[0],
                        reason=reason)
    return FKResult(
        q=q.reshape(shape),
        converged=conv.reshape(shape[:-1]),
        iterations=iters.reshape(shape[:-1]),
        residual=resid.reshape(shape[:-1]),
        fallback=fallback.reshape(shape[:-1]),
        reason=reason,
    )


def _check_options(options: Any) -> NewtonOptions:
    """``options`` itself if it is a :class:`NewtonOptions`, else ``TypeError`` naming it."""
    if not isinstance(options, NewtonOptions):
        raise TypeError(f"options: expected a parawrist.NewtonOptions, got {type(options).__name__}")
    return options


def _check_angles(x: Any, name: str) -> np.ndarray:
    """A (3,) float64 start orientation within the guess bound of :func:`fk`, else ``ValueError``."""
    x = as_angles(x, name)
    if x.shape != (3,):
        raise ValueError(f"{name}: expected one orientation of shape (3,), rad, got shape {x.shape}")
    return x


def _check_length(n: int) -> None:
    """Refuse a track longer than ``MAX_SIM_STEPS`` samples (~0.25 us a step; the result holds ~42 bytes one)."""
    work_limit("legs", "a track of this many samples", n, MAX_SIM_STEPS, unit="steps", seconds=2.5e-7 * n,
               nbytes=42.0 * n)


def fk_track(design: Design, legs: ArrayLike, q0: ArrayLike, *, q_prev: ArrayLike | None = None,
             options: NewtonOptions = _DEFAULT) -> FKResult:
    """Follow the platform along a time series of leg lengths (sensor readings).

    Each step is a local solve started from a prediction of the motion (``q_prev`` and
    ``q0`` are the first two poses of the history): the linear extrapolation
    ``2 q[k-1] - q[k-2]``, and near a singular surface the quadratic one
    ``3 q[k-1] - 3 q[k-2] + q[k-3]``, which follows a path bending across or along it.  The
    motion carries the solve across the surface, where two assembly modes meet and the leg
    lengths alone cannot tell them apart.

    ``ambiguous[k]`` says that another assembly mode of the same legs may lie within reach of
    step k, so the legs alone could have put the track on another branch there.  After every
    solve a lower bound on the distance to any other mode (from ``|det J|``, ``|J|_F`` and a
    bound on the legs' curvature; about 40 flops) is compared with
    :data:`~parawrist.tolerances.TRACK_REACH` (4) times the step's rotation (the larger of
    this and the previous step) plus :data:`~parawrist.tolerances.TRACK_REACH_FLOOR`.  Below
    it the step is flagged, and only then it pays extra: the solution is polished to
    ``tol / 1000`` and a second solve starts from the fold model's mirror image of it; of the
    two modes the one nearer the prediction (the one on the predicted side of
    ``det J = 0``) is kept.  About 3 Newton iterations per flagged step instead of 0-1;
    elsewhere nothing extra.  Far from singular poses (``|det J| / rp^3 >= 0.1``) the flag is
    never raised; every step where the track could have changed branch is flagged (measured
    in ``tests/test_fk_track_branches.py`` and ``benchmarks/fk_track_switches.py``).

    A flag is a warning, not a failure: the track is usually still right.  It cannot
    resolve what the data do not hold: a start on (or within a step of) the singular set
    with no ``q_prev``, at rest (e.g. home of a ``delta = 0`` design), has no motion to choose
    a branch by; its first steps are flagged and the branch taken is a guess (about half of
    such tracks end on the mirror path).  Give ``q_prev`` whenever the motion before ``q0``
    is known.  Compiled: the whole series runs in one call.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (n_steps, 3), m
        Leg lengths at successive instants (uniform or slowly varying sampling); at most
        ``MAX_SIM_STEPS`` (1e8) of them, as many as the longest simulation.
    q0 : array_like, shape (3,), rad
        Orientation at the first sample (its solve starts there; a pose just before works too).
        ``|angle| <= MAX_GUESS``, as for the guess of :func:`fk`.
    q_prev : array_like, shape (3,), rad, optional
        Orientation one sample before ``q0``: the motion into the first sample.  Default: none
        known (the second step starts from the first solution).
    options : NewtonOptions
        ``fallback`` is not used: a failed step is reported in ``converged``.

    Returns
    -------
    FKResult
        ``q`` of shape (n_steps, 3); ``converged``, ``iterations`` (of both solves at an
        ambiguous step), ``residual`` and ``ambiguous`` of shape (n_steps,).

    Raises
    ------
    TypeError
        ``design`` not a :class:`~parawrist.Design`, ``options`` not a :class:`NewtonOptions`.
    ValueError
        Non-finite, non-positive or wrongly shaped legs, or a non-finite, out-of-bound or
        wrongly shaped ``q0`` / ``q_prev``.
    """
    design = as_design(design)
    options = _check_options(options)
    if isinstance(legs, np.ndarray) and legs.ndim == 2:  # refuse a runaway before reading the series
        _check_length(legs.shape[0])
    legs = as_legs(legs)
    if legs.ndim != 2:
        raise ValueError(f"legs: expected a time series of shape (n_steps, 3), got {legs.shape}")
    _check_length(legs.shape[0])
    q0 = _check_angles(q0, "q0")
    has_prev = q_prev is not None
    q_prev = _check_angles(q_prev, "q_prev") if has_prev else q0
    n = legs.shape[0]
    q = np.empty((n, 3))
    conv = np.empty(n, dtype=np.bool_)
    iters = np.empty(n, dtype=np.int64)
    resid = np.empty(n)
    amb = np.empty(n, dtype=np.bool_)
    newton.fk_track(np.ascontiguousarray(legs), q_prev.copy(), q0.copy(), has_prev, TRACK_REACH, TRACK_REACH_FLOOR,
                    design.packed_geometry, options.packed, q, conv, iters, resid, amb)
    bad = int((~conv).sum())
    reason = "converged" if bad == 0 else f"{bad} of {n} steps did not converge (first at step {int(np.argmin(conv))})"
    n_amb = int(amb.sum())
    if n_amb:
        reason += f"; {n_amb} ambiguous steps (first at step {int(np.argmax(amb))})"
    return FKResult(q=q, converged=conv, iterations=iters, residual=resid,
                    fallback=np.zeros(n, dtype=np.bool_), reason=reason, ambiguous=amb)
