"""The intruder's path of Tab. 2: straight segments walked at constant speed (``docs/conventions.md``).

One way to make a :class:`~parawrist.sentry.track.Track` (:mod:`parawrist.sentry.track`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .._validate import instance_of, real_number
from ..aiming import TAB2_POINTS, aim_angles
from .reference import MAX_CONTROL_SAMPLES, control_samples, memory_words
from .track import Track

__all__ = ["IntruderPath", "tab2_path", "reference_trajectory", "TAB2_PATH_LENGTH"]

#: Length of the Tab. 2 path, m (77.5 m: the 11 straight segments between its 12 points).
TAB2_PATH_LENGTH = float(np.sum(np.linalg.norm(np.diff(TAB2_POINTS[:, :2], axis=0), axis=1)))


def IntruderPath(points: npt.ArrayLike, speed: float) -> Track:  # the former class, kept for its callers
    """A polyline walked at constant ``speed`` (m/s) from its first point at t = 0: the :class:`Track`
    :meth:`Track.from_waypoints` makes (``points`` (n, 2) m, X forward, Y left).

    Kept for the callers of the former ``IntruderPath`` class; its attributes (``points``, ``speed``,
    ``segment_lengths``, ``length``, ``duration``, ``waypoint_times``, ``position``, ``velocity``)
    are the track's.
    """
    return Track.from_waypoints(points, speed)


def tab2_path(speed: float = 1.4) -> Track:
    """The 12 points of Tab. 2 walked in order at ``speed`` m/s from t = 0 (default: walking, 1.4 m/s)."""
    return Track.from_waypoints(TAB2_POINTS[:, :2], speed, name="tab2")


def reference_trajectory(path: Track, dt: float, *, roll: float = 0.01, mount_height: float = 3.0,
                         target_height: float = 1.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Aim angles along the path sampled every ``dt`` s, with rates and accelerations.

    Returns ``(t (n,), q (n, 3), qd (n, 3), qdd (n, 3))`` (s, rad, rad/s, rad/s^2); rates by
    central differences of the sampled angles (the path has corners, so ``qdd`` has spikes there).
    ``dt`` must be a finite positive number giving at most
    :data:`~parawrist.sentry.reference.MAX_CONTROL_SAMPLES` samples (``ValueError`` naming it); ``path``
    a Track (``TypeError``).
    """
    instance_of("path", path, Track)
    if isinstance(dt, np.bool_):
        raise ValueError(f"dt: expected a number, got {dt!r}")
    dt = real_number("dt", dt, positive=True)
    est = control_samples(path.duration, dt)
    if est > MAX_CONTROL_SAMPLES:
        raise ValueError(f"dt: {dt:g} s over the track's {path.duration:.6g} s is {est:.3g} samples (about "
                         f"{memory_words(est * 80)} of memory: t, q, qd, qdd); at most {MAX_CONTROL_SAMPLES:.3g}")
    n = int(np.floor(path.duration / dt)) + 1
    t = path.start + np.arange(n) * dt
    xy = path.position(t)
    q = aim_angles(xy[:, 0], xy[:, 1], mount_height=mount_height, target_height=target_height, roll=roll)
    q[:, 2] = np.unwrap(q[:, 2])
    qd = np.gradient(q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    return t, q, qd, qdd
