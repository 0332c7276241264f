"""The sentry scenario of paper §9.2: aiming at a target on a track (by default the intruder of Tab. 2)."""

from ..aiming import TAB2_POINTS, aim_angles, line_of_sight, pointing_error
from .track import Track, read_track_csv

__all__ = ["aim_angles", "line_of_sight", "pointing_error", "TAB2_POINTS", "Track", "read_track_csv"]
