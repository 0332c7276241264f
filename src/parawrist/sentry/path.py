"""The intruder's path of Tab. 2: straight segments walked at constant speed (``docs/conventions.md``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..aiming import TAB2_POINTS, aim_angles

__all__ = ["IntruderPath", "tab2_path", "reference_trajectory", "TAB2_PATH_LENGTH"]

#: Length of the Tab. 2 path, m (77.5 m: the 11 straight segments between its 12 points).
TAB2_PATH_LENGTH = float(np.sum(np.linalg.norm(np.diff(TAB2_POINTS[:, :2], axis=0), axis=1)))


@dataclass(frozen=True)
class IntruderPath:
    """A polyline walked at constant speed, starting at its first point at t = 0.

    Attributes
    ----------
    points : (n, 2) m
        Waypoints (X forward, Y left) on the ground map.
    speed : float, m/s
    """

    points: np.ndarray
    speed: float

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"points: expected at least two finite (X, Y) points, got shape {pts.shape}")
        if not (np.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed: must be positive, got {self.speed!r} m/s")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)

    @property
    def segment_lengths(self) -> np.ndarray:
        """(n - 1,) m."""
        return np.linalg.norm(np.diff(self.points, axis=0), axis=1)

    @property
    def length(self) -> float:
        """Total length, m (77.5 m for Tab. 2)."""
        return float(self.segment_lengths.sum())

    @property
    def duration(self) -> float:
        """Time to walk the whole path, s."""
        return self.length / self.speed

    @property
    def waypoint_times(self) -> np.ndarray:
        """(n,) s: when each waypoint is reached."""
        return np.concatenate([[0.0], np.cumsum(self.segment_lengths)]) / self.speed

    def position(self, t: npt.ArrayLike) -> np.ndarray:
        """Ground position at time(s) ``t`` (s), ``(...) -> (..., 2)`` m; held at the ends."""
        t = np.asarray(t, dtype=np.float64)
        tw = self.waypoint_times
        x = np.interp(t, tw, self.points[:, 0])
        y = np.interp(t, tw, self.points[:, 1])
        return np.stack([x, y], axis=-1)

    def velocity(self, t: npt.ArrayLike) -> np.ndarray:
        """Ground velocity at time(s) ``t``, ``(...) -> (..., 2)`` m/s (right-continuous at waypoints; 0 after the end)."""
        t = np.asarray(t, dtype=np.float64)
        tw = self.waypoint_times
        seg = np.clip(np.searchsorted(tw, t, side="right") - 1, 0, len(tw) - 2)
        d = np.diff(self.points, axis=0)
        v = d / self.segment_lengths[:, None] * self.speed
        out = v[seg]
        out[(t >= tw[-1]) | (t < 0)] = 0.0
        return out


def tab2_path(speed: float = 1.4) -> IntruderPath:
    """The 12 points of Tab. 2 walked in order at ``speed`` m/s (default: walking, 1.4 m/s)."""
    return IntruderPath(TAB2_POINTS[:, :2].copy(), speed)


def reference_trajectory(path: IntruderPath, dt: float, *, roll: float = 0.01, mount_height: float = 3.0,
                         target_height: float = 1.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Aim angles along the path sampled every ``dt`` s, with rates and accelerations.

    Returns ``(t (n,), q (n, 3), qd (n, 3), qdd (n, 3))`` (s, rad, rad/s, rad/s^2); rates by
    central differences of the sampled angles (the path has corners, so ``qdd`` has spikes there).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be positive, got {dt!r}")
    n = int(np.floor(path.duration / dt)) + 1
    t = np.arange(n) * dt
    xy = path.position(t)
    q = aim_angles(xy[:, 0], xy[:, 1], mount_height=mount_height, target_height=target_height, roll=roll)
    q[:, 2] = np.unwrap(q[:, 2])
    qd = np.gradient(q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    return t, q, qd, qdd
