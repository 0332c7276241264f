"""A target track: timestamped ground positions, linear in time between rows (``CONVENTIONS.md``).

A :class:`Track` holds times ``t`` (n,) s, strictly increasing, ground positions ``xy`` (n, 2) m in
the ground map frame (X forward, Y left, origin below the rotation centre P) and optionally the
aim point's height ``z`` (n,) m above the ground (absent: the scenario's ``target_height``,
1.5 m by default).  Between rows the target moves on straight lines at constant speed; before the
first row and after the last it stays put.  A run on a track starts at its first time and ends at
its last.

Two ways to make one: :meth:`Track.from_waypoints` (a polyline walked at a constant speed; the
Tab. 2 path of the paper is ``tab2_path(speed)``, :mod:`parawrist.sentry.path`) and
:func:`read_track_csv` (a CSV file with a header ``t,x,y`` and optionally ``z``).

The *turns* of a track are the instants where its heading changes by more than
:data:`TURN_ANGLE_DEG` (20 deg): the heading is the direction of a row-to-row segment; segments
on which the target stands still are skipped, and the turn is dated at the start of the first
moving segment after it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .._io import read_number_csv
from ..tolerances import MAX_AIM_HEIGHT

__all__ = ["Track", "read_track_csv", "TURN_ANGLE_DEG", "DEFAULT_AIM_HEIGHT", "TRACK_COLUMNS"]

#: A track "turns" where its heading changes by more than this, deg (``CONVENTIONS.md``).
TURN_ANGLE_DEG = 20.0
#: The aim point's height above the ground when a track gives none, m.
DEFAULT_AIM_HEIGHT = 1.5
#: The columns of a track file: required and optional.
TRACK_COLUMNS = ("t", "x", "y", "z")
_REQUIRED = ("t", "x", "y")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)  # a private copy
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Track:
    """Timestamped ground positions of a target (SI), linear in time between rows.

    Attributes
    ----------
    t : (n,) s
        Strictly increasing, n >= 2.
    xy : (n, 2) m
        Ground position (X forward, Y left) in the ground map frame.
    z : (n,) m or None
        The aim point's height above the ground at each row, in ``[0, 1e4]`` m; None: the
        scenario's ``target_height`` (1.5 m by default).
    name : str
        A label for the outputs (e.g. ``"tab2"`` or the file it was read from).

    Raises
    ------
    ValueError
        Naming ``t``, ``xy`` or ``z`` and the first bad row (0-based index).
    """

    t: np.ndarray
    xy: np.ndarray
    z: np.ndarray | None = None
    name: str = field(default="")

    def __post_init__(self) -> None:
        t = _as_float("t", self.t)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t: expected (n,) times with n >= 2 (a start and an end), got shape {t.shape}")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise ValueError(f"t: row {bad[0]} is not finite ({t[bad[0]]!r})")
        step = np.flatnonzero(np.diff(t) <= 0)
        if step.size:
            i = step[0] + 1
            raise ValueError(f"t: must be strictly increasing; row {i} ({t[i]!r} s) is not after row {i - 1} "
                             f"({t[i - 1]!r} s)")
        xy = _as_float("xy", self.xy)
        if xy.shape != (t.size, 2):
            raise ValueError(f"xy: expected shape ({t.size}, 2) (one X, Y per time), got {xy.shape}")
        bad = np.flatnonzero(~np.all(np.isfinite(xy), axis=1))
        if bad.size:
            raise ValueError(f"xy: row {bad[0]} is not finite ({xy[bad[0]].tolist()!r})")
        object.__setattr__(self, "t", _frozen(t))
        object.__setattr__(self, "xy", _frozen(xy))
        if self.z is not None:
            z = _as_float("z", self.z)
            if z.shape != (t.size,):
                raise ValueError(f"z: expected shape ({t.size},) (one height per time), got {z.shape}")
            bad = np.flatnonzero(~(np.isfinite(z) & (z >= 0) & (z <= MAX_AIM_HEIGHT)))
            if bad.size:
                raise ValueError(f"z: row {bad[0]} ({z[bad[0]]!r} m) is not a height in [0, {MAX_AIM_HEIGHT:g}] m")
            object.__setattr__(self, "z", _frozen(z))
        if not isinstance(self.name, str):
            raise ValueError(f"name: expected a string, got {type(self.name).__name__}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_waypoints(cls, points: npt.ArrayLike, speed: float, *, z: npt.ArrayLike | None = None,
                       t0: float = 0.0, name: str = "") -> Track:
        """A polyline walked along straight segments at constant ``speed`` (m/s) from ``t0`` (s).

        ``points`` (m, 2) m, m >= 2, with no two consecutive points equal; ``z`` None (the
        scenario's target height), a height (m) or (m,) heights at the points.
        """
        pts = _as_float("points", points)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"points: expected at least two finite (X, Y) points, got shape {pts.shape}")
        if isinstance(speed, bool) or not isinstance(speed, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: must be a positive number of m/s, got {speed!r}")
        if isinstance(t0, bool) or not isinstance(t0, (int, float, np.integer, np.floating)) or not np.isfinite(t0):
            raise ValueError(f"t0: must be a finite number of seconds, got {t0!r}")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg == 0):
            raise ValueError(f"points: point {int(np.flatnonzero(seg == 0)[0]) + 1} repeats the one before it "
                             "(a walk at constant speed cannot stand still)")
        t = float(t0) + np.concatenate([[0.0], np.cumsum(seg)]) / speed
        zz = None
        if z is not None:
            zz = _as_float("z", z)
            if zz.ndim == 0:
                zz = np.full(pts.shape[0], float(zz))
        return cls(t, pts, zz, name)

    # ------------------------------------------------------------------ times
    @property
    def start(self) -> float:
        """First time, s (the run starts here)."""
        return float(self.t[0])

    @property
    def end(self) -> float:
        """Last time, s (the run ends here)."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        return float(self.t[-1] - self.t[0])

    # ------------------------------------------------------------------ the IntruderPath view
    @property
    def points(self) -> np.ndarray:
        """(n, 2) m: the rows' positions (the waypoints of a walk)."""
        return self.xy

    @property
    def waypoint_times(self) -> np.ndarray:
        """(n,) s: when each row's position is reached (= ``t``)."""
        return self.t

    @property
    def segment_lengths(self) -> np.ndarray:
        """(n - 1,) m."""
        return np.linalg.norm(np.diff(self.xy, axis=0), axis=1)

    @property
    def length(self) -> float:
        """Ground distance travelled, m (77.5 m for Tab. 2)."""
        return float(self.segment_lengths.sum())

    @property
    def speed(self) -> float:
        """Mean ground speed, m/s (``length / duration``; the speed of a walk)."""
        return self.length / self.duration

    # ------------------------------------------------------------------ motion
    def position(self, t: npt.ArrayLike) -> np.ndarray:
        """Ground position at time(s) ``t`` (s), ``(...) -> (..., 2)`` m; held before the start and after the end."""
        t = np.asarray(t, dtype=np.float64)
        return np.stack([np.interp(t, self.t, self.xy[:, 0]), np.interp(t, self.t, self.xy[:, 1])], axis=-1)

    def velocity(self, t: npt.ArrayLike) -> np.ndarray:
        """Ground velocity at time(s) ``t``, ``(...) -> (..., 2)`` m/s (right-continuous at the rows; 0 outside
        ``[start, end)``)."""
        t = np.asarray(t, dtype=np.float64)
        seg = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        v = np.diff(self.xy, axis=0) / np.diff(self.t)[:, None]
        out = v[seg]
        out[(t >= self.t[-1]) | (t < self.t[0])] = 0.0
        return out

    def aim_height(self, t: npt.ArrayLike, default: float = DEFAULT_AIM_HEIGHT) -> np.ndarray:
        """The aim point's height at time(s) ``t``, m: ``z`` interpolated, or ``default`` without ``z``."""
        t = np.asarray(t, dtype=np.float64)
        if self.z is None:
            return np.full(t.shape, float(default))
        return np.interp(t, self.t, self.z)

    def heading_changes(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the heading changes: ``(times (k,) s, signed changes (k,) rad in (-pi, pi])``.

        One entry per pair of consecutive moving segments (standing still is skipped), dated at the
        start of the later one; positive turns left (towards +Y).
        """
        d = np.diff(self.xy, axis=0)
        moving = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) > 0)
        if moving.size < 2:
            return np.zeros(0), np.zeros(0)
        h = np.arctan2(d[moving, 1], d[moving, 0])
        dh = np.angle(np.exp(1j * np.diff(h)))
        return self.t[moving[1:]].copy(), dh

    def turns(self, angle_deg: float = TURN_ANGLE_DEG) -> np.ndarray:
        """Times (s) where the heading changes by more than ``angle_deg`` (default 20 deg, ``CONVENTIONS.md``)."""
        tt, dh = self.heading_changes()
        return tt[np.abs(dh) > math.radians(angle_deg)]

    # ------------------------------------------------------------------ values
    def summary(self) -> dict[str, Any]:
        """A short JSON description: name, rows, start/end (s), length (m), turns, whether it has ``z``."""
        return {"name": self.name, "rows": int(self.t.size), "start_s": self.start, "end_s": self.end,
                "length_m": self.length, "turns": int(self.turns().size), "has_z": self.z is not None}

    def _key(self) -> tuple:
        return (self.t.tobytes(), self.xy.tobytes(), None if self.z is None else self.z.tobytes(), self.name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Track) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        z = "" if self.z is None else ", z"
        return (f"Track({self.name or 'unnamed'}: {self.t.size} rows{z}, {self.start:g}-{self.end:g} s, "
                f"{self.length:.1f} m)")


def _as_float(name: str, v: Any) -> np.ndarray:
    if isinstance(v, (str, bytes)):
        raise ValueError(f"{name}: expected numbers, got {type(v).__name__}")
    try:
        return np.array(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of numbers, got {type(v).__name__}") from None


# ---------------------------------------------------------------------------- the CSV file
def read_track_csv(path: str | os.PathLike[str], *, name: str | None = None) -> Track:
    """Read a track file: CSV, a header row ``t,x,y`` (any order) and optionally ``z``, one row per time.

    ``t`` s strictly increasing, ``x``, ``y`` m (ground map frame), ``z`` m the aim point's height
    (absent: the scenario's ``target_height``, 1.5 m by default).  Rows are numbered as in a
    spreadsheet (the header is row 1); blank lines are skipped.  ``name`` labels the track
    (default: the file's name).

    Raises
    ------
    ValueError
        ``"track FILE: row N ..."``: the file cannot be read, is empty or has one row only; a header
        with an unknown, duplicate or missing column; a row with a missing or extra cell, a cell that
        is not a number or not finite, a ``t`` not after the previous row's, a negative ``z``.
    """
    where = f"track {os.fspath(path)}"
    col, row_of = read_number_csv(path, where, columns=TRACK_COLUMNS, required=_REQUIRED, min_rows=2,
                                  columns_hint="the columns are t, x, y and optionally z",
                                  empty_hint="a header row t,x,y (and optionally z) and at least two rows",
                                  rows_hint="a track needs at least two (a start and an end time)")
    if "z" in col:
        for k, zk in enumerate(col["z"]):
            if not 0 <= zk <= MAX_AIM_HEIGHT:
                raise ValueError(f"{where}: row {row_of[k]}, column z: {zk:g} m is not a height in "
                                 f"[0, {MAX_AIM_HEIGHT:g}] m above the ground")
    label = os.path.basename(os.fspath(path)) if name is None else name
    try:
        return Track(col["t"], np.stack([col["x"], col["y"]], axis=-1), col.get("z"), label)
    except ValueError as e:  # pragma: no cover - the row checks above come first
        raise ValueError(f"{where}: {e}") from None
