"""Aiming the barrel (platform ``u`` axis) at a target on the ground (paper §9.2, Tab. 2).

Geometry only (it needs the rotation, nothing of the wrist's design), so it sits below
kinematics: the sentry and the optimiser both use it.

Mount (``docs/conventions.md``): ground map frame X forward, Y left, Z up, origin
on the ground below P.  The wrist hangs inverted with its base frame
``x = X, y = -Y, z = -Z`` and P at ``mount_height``; it aims at a point
``target_height`` above the ground.  The line of sight from P to the target is
therefore ``(X, -Y, mount_height - target_height)`` in the base frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import as_angles, as_vectors, real_array
from .errors import UnreachableError
from .rotations import rotation_unchecked
from .tolerances import GIMBAL_LOCK, MAX_AIM_HEIGHT, RESCALE_MAGNITUDE

__all__ = ["TAB2_POINTS", "line_of_sight", "aim_angles", "vertical_aim", "pointing_error"]

#: The ways :func:`aim_angles` treats a line of sight with no yaw (straight below or above the mount).
VERTICAL_MODES = ("raise", "hold")

#: Tab. 2 of the paper: (X, Y) m of the 12 path points, and the printed pitch, yaw (deg).
TAB2_POINTS = np.array(
    [
        [30.8, 20.8, -2.31, -34.03],
        [23.6, 15.0, -3.07, -32.44],
        [22.0, 5.6, -3.78, -14.28],
        [16.5, 0.0, -5.19, 0.0],
        [17.5, -6.5, -4.59, 20.37],
        [18.0, -13.0, -3.86, 35.83],
        [18.5, -21.0, -3.06, 48.62],
        [10.0, -21.0, -3.69, 64.53],
        [5.5, -18.8, -4.38, 73.69],
        [4.5, -13.0, -6.22, 70.9],
        [3.5, -6.5, -11.48, 61.69],
        [2.0, -3.0, -22.58, 56.31],
    ]
)
TAB2_POINTS.setflags(write=False)


def _height(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
        raise ValueError(f"{name}: must be a finite number of metres, got {v!r}")
    h = float(v)
    if abs(h) > MAX_AIM_HEIGHT:
        raise ValueError(f"{name}: must lie in [0, {MAX_AIM_HEIGHT:g}] m, got {v!r}")
    return h


def _heights(mount_height: float, target_height: Any) -> float | NDArray[np.float64]:
    """``mount_height - target_height`` (m) after checking both; ``target_height`` may be an array (one
    aim height per target, e.g. a track's ``z``), and then so is the result."""
    mh = _height("mount_height", mount_height)
    if mh <= 0:
        raise ValueError(f"mount_height: the rotation centre must be above the ground, got {mount_height} m")
    if np.ndim(target_height) == 0 and not isinstance(target_height, (list, tuple)):
        th = _height("target_height", target_height)
        if th < 0:
            raise ValueError(f"target_height: the aim point cannot be below the ground, got {target_height} m")
        return mh - th
    arr = real_array("target_height", target_height)
    if not np.all(np.isfinite(arr)):
        raise ValueError("target_height: must be finite numbers of metres")
    if arr.size and (np.min(arr) < 0 or np.max(arr) > MAX_AIM_HEIGHT):
        raise ValueError(f"target_height: must lie in [0, {MAX_AIM_HEIGHT:g}] m, got [{np.min(arr):g}, {np.max(arr):g}]")
    return mh - arr


def line_of_sight(x: ArrayLike, y: ArrayLike, *, mount_height: float = 3.0,
                  target_height: float | ArrayLike = 1.5) -> NDArray[np.float64]:
    """Unit line of sight from P to the target, in the base frame.

    Parameters
    ----------
    x, y : array_like, shape (...), m
        Target position on the ground map (X forward, Y left).
    mount_height : float, m
    target_height : float or array_like broadcastable to ``x``, m (one aim height per target)

    Returns
    -------
    los : ndarray, shape (..., 3)
        ``(X, -Y, mount_height - target_height)`` normalised.

    Raises
    ------
    UnreachableError
        If the target is at the rotation centre (no direction).
    """
    dz = _heights(mount_height, target_height)
    x = real_array("x", x)
    y = real_array("y", y)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x, y: target coordinates must be finite")
    try:
        x, y = np.broadcast_arrays(x, y)
    except ValueError:
        raise ValueError(f"x, y: shapes {x.shape} and {y.shape} do not broadcast") from None
    try:
        dzv = np.broadcast_to(dz, x.shape)
    except ValueError:
        raise ValueError(f"target_height: shape {np.shape(dz)} does not match the targets' shape {x.shape}") from None
    v = np.stack([x, -y, np.array(dzv, dtype=np.float64)], axis=-1)
    big = np.max(np.abs(v), axis=-1)
    if np.any(big == 0.0):
        raise UnreachableError("target: the aim point coincides with the rotation centre P; no direction to aim")
    v = v / big[..., None]  # scale first: the norm of a far target must not overflow
    return v / np.linalg.norm(v, axis=-1)[..., None]


def aim_angles(x: ArrayLike, y: ArrayLike, *, mount_height: float = 3.0, target_height: float | ArrayLike = 1.5,
               roll: ArrayLike = 0.01, vertical: str = "raise") -> NDArray[np.float64]:
    """Euler angles that point the barrel (platform ``u`` axis) at a ground target.

    ``u = R e_x = (cos yaw cos pitch, sin yaw cos pitch, -sin pitch)`` must equal
    the line of sight ``(X, -Y, dz) / n``, so ``pitch = -atan(dz / rho)`` and
    ``yaw = -atan2(Y, X)`` with ``rho = hypot(X, Y)``; roll about the barrel is
    free (§9.2; the paper uses 0.01 rad).

    Parameters
    ----------
    x, y : array_like, shape (...), m
    mount_height : float, m
    target_height : float or array_like broadcastable to ``x``, m
    roll : float or array_like, shape (...), rad (|roll| <= MAX_POSE_ANGLE, 1e6)
    vertical : ``"raise"`` (default) or ``"hold"``
        What to do with a target straight below (or above) the mount (:func:`vertical_aim`), whose
        yaw is undefined: ``"raise"`` refuses it (``UnreachableError``); ``"hold"`` gives it the pitch
        of the vertical (-+pi/2, exactly) and holds the yaw of the nearest defined target before it in
        the flattened order (after it if none is before; 0 if none is defined), the aim of a track
        whose target walks under the mount (the sentry's reference: that instant is out of reach).

    Returns
    -------
    q : ndarray, shape (..., 3), rad
        ``[roll, pitch, yaw]``.

    Raises
    ------
    UnreachableError
        The target is at the rotation centre (:func:`line_of_sight`), or with ``vertical="raise"``
        straight below or above it.
    """
    if not isinstance(vertical, str) or vertical not in VERTICAL_MODES:
        raise ValueError(f"vertical: expected one of {VERTICAL_MODES}, got {vertical!r}")
    los = line_of_sight(x, y, mount_height=mount_height, target_height=target_height)
    rho = np.hypot(los[..., 0], los[..., 1])
    up = rho <= GIMBAL_LOCK  # (nearly) vertical: yaw is not determined
    if vertical == "raise" and np.any(up):
        raise UnreachableError(
            "target: straight below (or above) the mount, pitch = +-90 deg is the Euler-angle singularity; "
            "yaw is undefined there"
        )
    roll = as_angles(roll, "roll", last=None)  # it becomes the roll of the orientations
    pitch = np.arctan2(-los[..., 2], rho)
    yaw = np.arctan2(los[..., 1], los[..., 0])
    if np.any(up):  # "hold": the vertical's pitch, the nearest defined yaw (before, else after, else 0)
        flat_up, flat_yaw = up.reshape(-1), yaw.reshape(-1).copy()
        k = np.arange(flat_up.size)
        defined = np.flatnonzero(~flat_up)
        if defined.size:
            j = np.searchsorted(defined, k, side="right") - 1  # the last defined sample at or before k
            src = np.where(j >= 0, defined[np.maximum(j, 0)], defined[0])
            flat_yaw = flat_yaw[src]
        else:
            flat_yaw[:] = 0.0
        yaw = flat_yaw.reshape(yaw.shape)
        pitch = np.where(up, np.copysign(np.pi / 2, -los[..., 2]), pitch)
    try:
        roll = np.broadcast_to(roll, pitch.shape)
    except ValueError:
        raise ValueError(f"roll: shape {roll.shape} does not match the targets' shape {pitch.shape}") from None
    return np.stack([roll, pitch, yaw], axis=-1)


def vertical_aim(x: ArrayLike, y: ArrayLike, *, mount_height: float = 3.0,
                 target_height: float | ArrayLike = 1.5) -> NDArray[np.bool_]:
    """(...) bool: the targets straight below (or above) the mount, whose line of sight has no yaw
    (``|cos pitch| <= GIMBAL_LOCK``): those :func:`aim_angles` refuses, or holds with ``vertical="hold"``.

    ``x``, ``y`` (...) m and the heights as :func:`line_of_sight` (which raises for a target at P).
    """
    los = line_of_sight(x, y, mount_height=mount_height, target_height=target_height)
    return np.asarray(np.hypot(los[..., 0], los[..., 1]) <= GIMBAL_LOCK)


def pointing_error(q: ArrayLike, los: ArrayLike) -> NDArray[np.float64]:
    """Angle between the barrel axis ``R(q) e_x`` and the line of sight, rad.

    Parameters
    ----------
    q : array_like, shape (..., 3), rad
    los : array_like, shape (..., 3)
        Line of sight (need not be normalised).

    Returns
    -------
    err : ndarray, shape (...), rad, in ``[0, pi]``
    """
    u = rotation_unchecked(as_angles(q, "q"))[..., :, 0]
    los = as_vectors(los, "los")
    big = np.max(np.abs(los), axis=-1)
    if np.any(big == 0.0):
        raise ValueError("los: a zero line of sight has no direction")
    far = (big > RESCALE_MAGNITUDE) | (big < 1.0 / RESCALE_MAGNITUDE)
    if np.any(far):  # scale first: a far line of sight (1e200) must not overflow the products
        los = np.where(far[..., None], los / big[..., None], los)
    c = np.cross(u, los)
    return np.arctan2(np.linalg.norm(c, axis=-1), np.sum(u * los, axis=-1))
