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
from ..._validate import as_legs, as_vectors
from ...design import Design
from ...errors import NoAssemblyError
from ...rotations import rotation_angle, rotation_unchecked
from ...tolerances import MAX_GUESS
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
_F64 = np.dtype(np.float64)
_S3 = (3,)


def _plain(x: Any) -> bool:
    """A flat list/tuple of three real numbers (anything else takes the checked path)."""
    return isinstance(x, (list, tuple)) and len(x) == 3 and all(isinstance(v, (int, float)) for v in x)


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
    ValueError
        Non-finite, non-positive or wrongly shaped input.
    NoAssemblyError
        Some leg set has no real assembly (the fallback found no mode).
    """
    # One pose: one compiled call.  The kernel checks the numbers (and the guess bound
    # MAX_GUESS) only to decide whether it may answer; any failure falls through to the
    # checked path below, which raises the errors.  Float64 arrays skip the conversion.
    pose: tuple[np.ndarray, np.ndarray] | None
    if (type(legs) is np.ndarray and type(guess) is np.ndarray and legs.shape == _S3 and guess.shape == _S3
            and legs.dtype is _F64 and guess.dtype is _F64):
        pose = legs, guess
    else:
        pose = _single_pose(legs, guess)
    if pose is not None:
        q = np.empty(3)
        status, it, res = newton.fk_one_checked(pose[0], pose[1], design.packed_geometry, options.packed, q)
        if status == 0:
            return FKResult._single(q, it, res)
    legs = as_legs(legs)
    guess = np.zeros(3) if guess is None else as_vectors(guess, "guess")
    if np.any(np.abs(guess) > MAX_GUESS):
        raise ValueError(f"guess: angles beyond +-{MAX_GUESS:g} rad cannot be unwrapped to 1e-12 rad in float64; "
                         "reduce them modulo 2 pi")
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


def fk_track(design: Design, legs: ArrayLike, q0: ArrayLike, *, q_prev: ArrayLike | None = None,
             options: NewtonOptions = _DEFAULT) -> FKResult:
    """Follow the platform along a time series of leg lengths (sensor readings).

    Each step is a local solve whose guess is the linear extrapolation of the two
    previous solutions, so the track stays on its branch even where it crosses a
    singular surface (there the two assembly modes meet and the leg lengths
    alone cannot tell them apart; a guess equal to the previous pose can then
    switch branch).  Compiled: the whole series runs in one call.

    Parameters
    ----------
    design : Design
    legs : array_like, shape (n_steps, 3), m
        Leg lengths at successive instants (uniform or slowly varying sampling).
    q0 : array_like, shape (3,), rad
        Orientation at (or just before) the first sample.
    q_prev : array_like, shape (3,), rad, optional
        Orientation one sample before ``q0``; default ``q0`` (start at rest).
    options : NewtonOptions
        ``fallback`` is not used: a failed step is reported in ``converged``.

    Returns
    -------
    FKResult
        ``q`` of shape (n_steps, 3).
    """
    legs = as_legs(legs)
    if legs.ndim != 2:
        raise ValueError(f"legs: expected a time series of shape (n_steps, 3), got {legs.shape}")
    q0 = as_vectors(q0, "q0")
    q_prev = q0 if q_prev is None else as_vectors(q_prev, "q_prev")
    if q0.shape != (3,) or q_prev.shape != (3,):
        raise ValueError("q0, q_prev: expected shape (3,)")
    n = legs.shape[0]
    q = np.empty((n, 3))
    conv = np.empty(n, dtype=np.bool_)
    iters = np.empty(n, dtype=np.int64)
    resid = np.empty(n)
    newton.fk_track(np.ascontiguousarray(legs), q_prev.copy(), q0.copy(), design.packed_geometry, options.packed,
                    q, conv, iters, resid)
    bad = int((~conv).sum())
    reason = "converged" if bad == 0 else f"{bad} of {n} steps did not converge (first at step {int(np.argmin(conv))})"
    return FKResult(q=q, converged=conv, iterations=iters, residual=resid,
                    fallback=np.zeros(n, dtype=np.bool_), reason=reason)
